"""Shared plumbing of the headchair_vision nodes: parameter descriptors and the main loop."""
from __future__ import annotations

import sys
from typing import Callable, List, Optional

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from .core.errors import VisionError


def descriptor(text: str, lo: Optional[float] = None, hi: Optional[float] = None,
               integer: bool = False, read_only: bool = True) -> ParameterDescriptor:
    """A ParameterDescriptor with description (units in the text), range and read_only."""
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None and hi is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
    return d


def run(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None) -> None:
    """Init rclpy, spin the node until shutdown or until its ``done`` attribute turns true.

    rclpy 7.1.6's init() returns None (no context manager), so shut down explicitly. A start-up
    failure of the core (missing device, unreadable file, bad parameter) exits with code 1.
    """
    rclpy.init(args=args)
    node: Optional[Node] = None
    try:
        node = factory()
        while rclpy.ok() and not getattr(node, 'done', False):
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (VisionError, ValueError) as exc:
        print(f'{name}: {exc}', file=sys.stderr, flush=True)
        raise SystemExit(1) from None
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
