"""Process entry helper for the chair executables (driver_node here, sim_node in headchair_sim)."""
from __future__ import annotations

from typing import Callable, List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def spin_node(factory: Callable[[], Node], args: Optional[List[str]] = None) -> None:
    """Init rclpy, spin the node until shutdown, destroy it (Ctrl-C and SIGTERM are normal exits).

    rclpy 7.1.6's init() returns None, not a context manager, so shut down explicitly. Destroying
    the node is what stops driver_node's serial thread after a last zero CMD_VEL.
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
