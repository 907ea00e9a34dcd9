"""Plumbing of the headchair_vision nodes: headchair_fusion's descriptors, headchair_common's loop."""
from __future__ import annotations

from typing import Callable, List, Optional

from headchair_common.process import run_node
from headchair_fusion.node_util import descriptor
from rclpy.node import Node

from .core.errors import VisionError

__all__ = ['descriptor', 'run']


def run(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None) -> None:
    """Spin a vision node; a VisionError or ValueError at start-up exits with code 1."""
    run_node(name, factory, args, startup_errors=(VisionError, ValueError))
