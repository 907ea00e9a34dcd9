"""Process entry helper shared by the console scripts of headchair_control."""
from __future__ import annotations

from typing import Callable, List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def spin_node(factory: Callable[[], Node], args: Optional[List[str]] = None) -> None:
    """Init rclpy, spin the node until shutdown, clean up (Ctrl-C is a normal exit).

    rclpy 7.1.6's init() returns None, not a context manager, so shut down explicitly.
    """
    rclpy.init(args=args)
    node: Optional[Node] = None
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # SIGINT/SIGTERM: rclpy shuts the context down from its signal thread, and an executor
        # building its wait set just then raises RCLError instead (ros2/rclpy#1166)
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
