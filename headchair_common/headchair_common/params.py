"""Parameter descriptors: a description, an inclusive range and read_only in one call.

rclpy enforces the range itself (values outside are refused with the endpoints in the reason),
so a node only states the range once, next to the description a user reads.
"""
from __future__ import annotations

from typing import Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

__all__ = ['descriptor']


def descriptor(text: str, lo: Optional[float] = None, hi: Optional[float] = None,
               integer: bool = False, read_only: bool = True,
               choices: Sequence[str] = ()) -> ParameterDescriptor:
    """Build a ParameterDescriptor with an inclusive range and, optionally, a closed set of words.

    Read-only is the default: safety-relevant values are set once at launch from the per-user
    YAML, never changed under a moving chair. ``choices`` is only documented in
    ``additional_constraints``; the node checks the value (rclpy has no string-set constraint).
    """
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None and hi is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    if choices:
        d.additional_constraints = 'one of: ' + ', '.join(choices)
    return d
