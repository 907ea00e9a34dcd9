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
