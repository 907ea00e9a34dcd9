"""Every executable's process life: a signal's shutdown racing the executor is a clean exit.

rclpy shuts the context down from its signal thread; an executor that was just building its wait
set then raises RCLError ("the given context is not valid") instead of ExternalShutdownException
(ros2/rclpy#1166), which would make a clean SIGTERM stop look like a failure (exit 1).
Each case runs in its own interpreter (the helpers init the default context): a node whose timer
shuts the context down and raises that error, as the race does, must end in a clean exit; a
RuntimeError while the context is still up must stay a failure; a start-up error is exit 1 with
the node's name.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

RUN_NODE = """
import sys
import rclpy
from rclpy.node import Node
from headchair_common.process import run_node

def factory():
    if sys.argv[1] == 'startup':
        raise ValueError('port must be set')
    node = Node('process_probe')
    def tick():
        if sys.argv[1] == 'race':
            rclpy.shutdown()
        raise RuntimeError('failed to initialize wait set: the given context is not valid')
    node.create_timer(0.05, tick)
    return node

run_node('probe_node', factory, startup_errors=(ValueError,))
print('clean exit')
"""

ROS_PROCESS = """
import sys
import rclpy
from headchair_common.process import ros_process

with ros_process():
    if sys.argv[1] == 'race':
        rclpy.shutdown()
    raise RuntimeError('failed to initialize wait set: the given context is not valid')
print('clean exit')
"""


CTRL_C = """
import os, signal, time
import rclpy
from headchair_common.process import ros_process

with ros_process():
    os.kill(os.getpid(), signal.SIGINT)
    t0 = time.monotonic()
    while rclpy.ok() and time.monotonic() - t0 < 5.0:
        pass                      # a KeyboardInterrupt would land here, at any bytecode
    print('context down' if not rclpy.ok() else 'context still up', flush=True)
print('default back' if signal.getsignal(signal.SIGINT) is signal.default_int_handler
      else 'no-op left', flush=True)
print('clean exit')
"""


def test_ctrl_c_shuts_the_context_down_without_a_keyboard_interrupt() -> None:
    """SIGINT ends the process through rclpy's shutdown, not a KeyboardInterrupt mid-teardown.

    A KeyboardInterrupt raised inside the executor's teardown of its SIGINT guard condition
    segfaulted two CI runs; here it would skip the loop's last line. Once rclpy is down, Ctrl-C
    is Python's again, so a process stuck after its shutdown can still be interrupted.
    """
    proc = _run(CTRL_C, '')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ['context', 'down', 'default', 'back', 'clean', 'exit'], \
        proc.stdout


def _run(script: str, mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', textwrap.dedent(script), mode],
                          capture_output=True, text=True, timeout=60, env=dict(os.environ))


@pytest.mark.parametrize('script', [RUN_NODE, ROS_PROCESS], ids=['run_node', 'ros_process'])
def test_shutdown_race_is_a_clean_exit(script: str) -> None:
    proc = _run(script, 'race')
    assert proc.returncode == 0, proc.stderr
    assert 'clean exit' in proc.stdout


@pytest.mark.parametrize('script', [RUN_NODE, ROS_PROCESS], ids=['run_node', 'ros_process'])
def test_runtime_error_with_the_context_up_still_fails(script: str) -> None:
    proc = _run(script, 'bug')
    assert proc.returncode != 0 and 'clean exit' not in proc.stdout
    assert 'context is not valid' in proc.stderr


def test_startup_error_is_exit_1_with_one_line() -> None:
    proc = _run(RUN_NODE, 'startup')
    assert proc.returncode == 1
    assert proc.stderr.strip() == 'probe_node: port must be set'


SPIN = """
import sys
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from headchair_common.process import run_node

class Probe(Node):
    def __init__(self):
        super().__init__('spin_probe')
        self.done = False
        pub = self.create_publisher(Float64, 'probe', 10)
        self.create_subscription(Float64, 'probe', self.on_msg, 10)
        self.create_timer(0.02, lambda: pub.publish(Float64(data=1.0)))
        self.count = 0
        if sys.argv[1] == 'coroutine':
            self.answer = Future()
            self.create_service(Trigger, 'probe_srv', self.on_srv,
                                callback_group=MutuallyExclusiveCallbackGroup())
            self.client = self.create_client(Trigger, 'probe_srv')
            self.call = None

    def on_msg(self, _msg):
        self.count += 1
        if self.count == 5:
            print('spinning', flush=True)
        if sys.argv[1] == 'raise' and self.count == 10:
            raise ValueError('bad message in a callback')
        if sys.argv[1] == 'coroutine':
            if self.call is None and self.client.service_is_ready():
                self.call, self.called_at = self.client.call_async(Trigger.Request()), self.count
            if self.call is not None and self.count == self.called_at + 20:
                self.answer.set_result('answered 20 messages after the call')
            if self.call is not None and self.call.done():
                print(self.call.result().message, flush=True)
                self.done = True

    async def on_srv(self, _req, resp):
        resp.message = await self.answer
        return resp

run_node('spin_probe', Probe, coroutines=sys.argv[1] == 'coroutine')
print('clean exit', flush=True)
"""


@pytest.fixture
def start():
    """Start the SPIN probe (mode, executor); whatever happens, no probe outlives its test."""
    procs = []

    def _start(mode: str, executor: str) -> subprocess.Popen:
        procs.append(subprocess.Popen([sys.executable, '-c', textwrap.dedent(SPIN), mode],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                      env=dict(os.environ, HEADCHAIR_EXECUTOR=executor)))
        return procs[-1]
    yield _start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize('executor', ['events', 'single'])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_stops_a_spinning_node_cleanly(start, executor: str, sig: signal.Signals) -> None:
    """Ctrl-C or graph.sh's SIGTERM while messages flow: exit 0 within 10 s, node destroyed."""
    proc = start('spin', executor)
    assert proc.stdout.readline().strip() == 'spinning', proc.stderr.read()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert 'clean exit' in out


@pytest.mark.parametrize('executor', ['events', 'single'])
def test_an_exception_in_a_callback_ends_the_process_with_its_traceback(start, executor) -> None:
    """A node bug must kill the process (graph.sh then stops the graph), never hang it spinning.

    (The EventsExecutor's own spin() busy-loops forever after one: run_node must not use it.)
    """
    proc = start('raise', executor)
    _out, err = proc.communicate(timeout=20)
    assert proc.returncode == 1
    assert 'ValueError: bad message in a callback' in err


def test_a_node_with_coroutine_callbacks_gets_them_awaited(start) -> None:
    """An async service (kinematic_node's calibrate) answers once its future completes."""
    proc = start('coroutine', 'events')
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert 'answered 20 messages after the call' in out and 'clean exit' in out


def test_an_unknown_executor_choice_is_refused(start) -> None:
    """HEADCHAIR_EXECUTOR accepts events or single only; anything else fails at start."""
    proc = start('spin', 'multi')
    _out, err = proc.communicate(timeout=20)
    assert proc.returncode != 0
    assert "HEADCHAIR_EXECUTOR must be 'events' or 'single', not 'multi'" in err
