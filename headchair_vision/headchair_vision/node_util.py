"""Plumbing of the headchair_vision nodes: the shared descriptors and main loop of headchair_fusion."""
from __future__ import annotations

from typing import Callable, List, Optional

from headchair_fusion.node_util import descriptor
from headchair_fusion.node_util import run as _run
from rclpy.node import Node

from .core.errors import VisionError

__all__ = ['descriptor', 'run']


def run(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None) -> None:
    """Spin a vision node; a VisionError or ValueError at start-up exits with code 1."""
    _run(name, factory, args, startup_errors=(VisionError, ValueError))
