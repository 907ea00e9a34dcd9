"""Parameter descriptors shared by the fusion and vision nodes.

headchair_vision already depends on headchair_fusion (headchair_estimate runs the fusion core
in-process), so its nodes use this too instead of a copy; the main loop is headchair_common's.
"""
from __future__ import annotations

from typing import Optional

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def descriptor(text: str, lo: Optional[float] = None, hi: Optional[float] = None,
               integer: bool = False, read_only: bool = True) -> ParameterDescriptor:
    """ParameterDescriptor with an inclusive range (rclpy then refuses values outside)."""
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None and hi is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d
