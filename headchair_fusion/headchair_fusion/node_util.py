"""Node plumbing shared by the fusion and vision executables: parameter descriptors, main loop.

headchair_vision already depends on headchair_fusion (headchair_estimate runs the fusion core
in-process), so its nodes use these too instead of a copy.
"""
from __future__ import annotations

import sys
from typing import Callable, List, Optional, Tuple, Type

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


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


def run(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None,
        startup_errors: Tuple[Type[BaseException], ...] = (ValueError,)) -> None:
    """Init rclpy, spin the node until shutdown or until its ``done`` attribute turns true.

    rclpy 7.1.6's init() returns None (no context manager), so shut down explicitly. One of
    ``startup_errors`` (missing device, unreadable file, bad parameter) exits with code 1 and a
    one-line message instead of a traceback.
    """
    rclpy.init(args=args)
    node: Optional[Node] = None
    try:
        node = factory()
        while rclpy.ok() and not getattr(node, 'done', False):
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except startup_errors as exc:
        print(f'{name}: {exc}', file=sys.stderr, flush=True)
        raise SystemExit(1) from None
    except RuntimeError:
        # SIGINT/SIGTERM: rclpy shuts the context down from its signal thread, and an executor
        # building its wait set just then raises RCLError instead (ros2/rclpy#1166)
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
