"""One process's rclpy life: init, spin, and a signal's shutdown as a normal exit.

Every headchair executable runs as its own process (one node per process, as `ros2 run` starts
them), so each needs the same start-up and tear-down. It lives here once, because the tear-down
has a trap: rclpy shuts the context down from its signal thread on SIGINT/SIGTERM, and an
executor that is building its wait set at that moment raises RCLError ("the given context is not
valid") instead of ExternalShutdownException (ros2/rclpy#1166), which would turn a clean stop
(headchair_record after writing its whole bag, say) into exit 1.

The executor is rclpy's C++ EventsExecutor (rclpy.experimental, in Jazzy since 7.1): on this
project's graph the Python SingleThreadedExecutor rebuilt its wait set in Python on every wakeup
and cost 1-1.4 ms of CPU per callback, so nodes that mostly forward 50 Hz messages took 15-25 %
of a core each and the whole graph starved a 2-core machine (bench/bench_executor.py measures
both). It is only ever driven through ``spin_once``: its ``spin()`` neither returns on a signal's
shutdown nor after an exception in a callback (measured, rclpy 7.1.5), where ``spin_once``
raises both. It cannot await a coroutine callback either (it hands the coroutine to
send_response), so a node with one (a calibrate service answered when the calibration ends) runs
on the Python executor. HEADCHAIR_EXECUTOR=single selects the Python executor for every node.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Callable, Iterator, List, Optional, Tuple, Type

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from headchair_common.params import UndeclaredParameterError, check_declared

__all__ = ['make_executor', 'ros_process', 'run_node', 'spin_until']


@contextmanager
def ros_process(args: Optional[List[str]] = None) -> Iterator[None]:
    """rclpy.init on entry, shutdown on exit; Ctrl-C, SIGTERM and their race end the body quietly.

    rclpy 7.1.6's init() returns None, not a context manager, hence this one. A RuntimeError while
    the context is still up is a real failure and propagates; SystemExit always does.
    """
    _dump_tracebacks_on_faults()
    previous_sigint = _no_keyboard_interrupt()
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
        if previous_sigint is not None:
            signal.signal(signal.SIGINT, previous_sigint)


def _no_keyboard_interrupt() -> Optional[Callable]:
    """Ctrl-C stops the process through rclpy's context shutdown, never as KeyboardInterrupt.

    rclpy's SIGINT handler shuts the context down and then calls the handler installed before
    rclpy.init; Python's default one raises KeyboardInterrupt at whatever bytecode runs next,
    which can be inside the executor's teardown of its SIGINT guard condition: CI saw that
    segfault twice on SIGINT (never on SIGTERM, which raises nothing), in
    ``SignalHandlerGuardCondition.destroy`` under ``Executor.shutdown``. A no-op handler
    installed first is the one rclpy chains to. A SIGINT the process inherited as ignored (the
    background children of graph.sh, POSIX) stays ignored. Returns the handler to put back once
    rclpy is down, so a process stuck after its shutdown still ends on Ctrl-C.
    """
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return None
    return signal.signal(signal.SIGINT, lambda _signum, _frame: None)


def _dump_tracebacks_on_faults() -> None:
    """A node that crashes in C code or stops answering must leave its Python stack in its log.

    A segfault or abort in OpenCV, rclpy or the middleware would otherwise end the process with
    no line at all (graph.sh execs each node, so no shell reports the signal); SIGUSR1 dumps
    every thread's stack of a node that hangs, without stopping it (a test harness that finds a
    node silent asks for it).
    """
    faulthandler.enable(file=sys.stderr, all_threads=True)
    if hasattr(signal, 'SIGUSR1'):
        faulthandler.register(signal.SIGUSR1, file=sys.stderr, all_threads=True)


def make_executor(context: Optional[Context] = None, coroutines: bool = False) -> Executor:
    """EventsExecutor unless the node has coroutine callbacks or HEADCHAIR_EXECUTOR=single."""
    choice = os.environ.get('HEADCHAIR_EXECUTOR', 'events')
    if choice == 'single' or coroutines:
        return SingleThreadedExecutor(context=context)
    if choice != 'events':
        raise ValueError(f"HEADCHAIR_EXECUTOR must be 'events' or 'single', not {choice!r}")
    return EventsExecutor(context=context)


def spin_until(executor: Executor, done: Callable[[], bool] = lambda: False,
               context: Optional[Context] = None) -> None:
    """Spin ``executor`` until ``context`` (default: rclpy's) shuts down or ``done()`` is true.

    ``spin_once`` with a timeout, never ``spin()``: see the module doc.
    """
    ctx = context if context is not None else rclpy.get_default_context()
    while ctx.ok() and not done():
        executor.spin_once(timeout_sec=0.1)


def run_node(name: str, factory: Callable[[], Node], args: Optional[List[str]] = None,
             startup_errors: Tuple[Type[BaseException], ...] = (),
             coroutines: bool = False) -> None:
    """Spin the node ``factory`` makes until shutdown or until its ``done`` attribute turns true.

    One of ``startup_errors`` (missing device, unreadable file, bad parameter) exits with code 1
    and a one-line message instead of a traceback, and so does a parameter key the node does not
    declare (a misspelled gain must never leave the default silently in force). The node is
    always destroyed, which is what stops driver_node's serial thread after a last zero command.
    ``coroutines``: the node has ``async def`` callbacks (see the module doc).
    """
    with ros_process(args):
        node: Optional[Node] = None
        executor = make_executor(coroutines=coroutines)
        try:
            node = factory()
            check_declared(node)
            executor.add_node(node)
            spin_until(executor, lambda: bool(getattr(node, 'done', False)))
        except (UndeclaredParameterError, *startup_errors) as exc:
            print(f'{name}: {exc}', file=sys.stderr, flush=True)
            raise SystemExit(1) from None
        finally:
            executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
