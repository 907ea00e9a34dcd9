"""Main loop of the headchair_vision nodes: headchair_common's, with vision's start-up errors."""
from __future__ import annotations

from typing import Callable, List, Optional

from headchair_common.process import run_node
from rclpy.node import Node

from .core.errors import VisionError

__all__ = ['run']


def run(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None,
        coroutines: bool = False) -> None:
    """Spin a vision node; a VisionError or ValueError at start-up exits with code 1."""
    run_node(name, factory, args, startup_errors=(VisionError, ValueError), coroutines=coroutines)
