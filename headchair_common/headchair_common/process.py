"""One process's rclpy life: init, spin, and a signal's shutdown as a normal exit.

Every headchair executable runs as its own process (one node per process, as `ros2 run` starts
them), so each needs the same start-up and tear-down. It lives here once, because the tear-down
has a trap: rclpy shuts the context down from its signal thread on SIGINT/SIGTERM, and an
executor that is building its wait set at that moment raises RCLError ("the given context is not
valid") instead of ExternalShutdownException (ros2/rclpy#1166), which would turn a clean stop
(headchair_record after writing its whole bag, say) into exit 1.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Callable, Iterator, List, Optional, Tuple, Type

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from headchair_common.params import UndeclaredParameterError, check_declared

__all__ = ['ros_process', 'run_node']


@contextmanager
def ros_process(args: Optional[List[str]] = None) -> Iterator[None]:
    """rclpy.init on entry, shutdown on exit; Ctrl-C, SIGTERM and their race end the body quietly.

    rclpy 7.1.6's init() returns None, not a context manager, hence this one. A RuntimeError while
    the context is still up is a real failure and propagates; SystemExit always does.
    """
    rclpy.init(args=args)
    try:
        yield
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
    finally:
        rclpy.try_shutdown()


def run_node(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None,
             startup_errors: Tuple[Type[BaseException], ...] = ()) -> None:
    """Spin the node ``factory`` makes until shutdown or until its ``done`` attribute turns true.

    One of ``startup_errors`` (missing device, unreadable file, bad parameter) exits with code 1
    and a one-line message instead of a traceback, and so does a parameter key the node does not
    declare (a misspelled gain must never leave the default silently in force). The node is
    always destroyed, which is what stops driver_node's serial thread after a last zero command.
    """
    with ros_process(args):
        node: Optional[Node] = None
        executor = SingleThreadedExecutor()
        try:
            node = factory()
            check_declared(node)
            executor.add_node(node)
            while rclpy.ok() and not getattr(node, 'done', False):
                executor.spin_once(timeout_sec=0.1)
        except (UndeclaredParameterError, *startup_errors) as exc:
            print(f'{name}: {exc}', file=sys.stderr, flush=True)
            raise SystemExit(1) from None
        finally:
            executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
