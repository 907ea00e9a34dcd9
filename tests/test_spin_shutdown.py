"""Every node's main loop: a signal's shutdown racing the executor is a clean exit, a bug is not.

rclpy shuts the context down from its signal thread; an executor that was just building its wait
set then raises RCLError ("the given context is not valid") instead of ExternalShutdownException
(ros2/rclpy#1166). CI saw headchair_record exit 1 on SIGTERM that way after writing its bag. Each
process helper is run in its own interpreter (they init the default context) with a node whose
timer shuts the context down and raises that error, as the race does; and with a node that raises
while the context is still up, which must stay a failure.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

HELPERS = {
    'headchair_control': 'from headchair_control.run import spin_node as helper',
    'headchair_driver': 'from headchair_driver.run import spin_node as helper',
    'headchair_fusion': ('from functools import partial\n'
                         'from headchair_fusion.node_util import run\n'
                         "helper = partial(run, 'probe')"),
}

SCRIPT = '''
import sys
import rclpy
from rclpy.node import Node
{helper}

def factory():
    node = Node('spin_shutdown_probe')
    def tick():
        if sys.argv[1] == 'race':
            rclpy.shutdown()
        raise RuntimeError('failed to initialize wait set: the given context is not valid')
    node.create_timer(0.05, tick)
    return node

helper(factory=factory, args=None)
print('clean exit')
'''


def _run(package: str, mode: str) -> subprocess.CompletedProcess:
    code = textwrap.dedent(SCRIPT).format(helper=HELPERS[package])
    return subprocess.run([sys.executable, '-c', code, mode], capture_output=True, text=True,
                          timeout=60, env=dict(os.environ))


@pytest.mark.parametrize('package', sorted(HELPERS))
def test_shutdown_race_is_a_clean_exit(package: str) -> None:
    proc = _run(package, 'race')
    assert proc.returncode == 0, proc.stderr
    assert 'clean exit' in proc.stdout


@pytest.mark.parametrize('package', sorted(HELPERS))
def test_runtime_error_with_the_context_up_still_fails(package: str) -> None:
    proc = _run(package, 'bug')
    assert proc.returncode != 0
    assert 'context is not valid' in proc.stderr
