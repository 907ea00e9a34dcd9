"""scripts/graph.sh supervises its children: clean stop on SIGTERM, named failure when one dies."""
import os
import pathlib
import signal
import subprocess
import time


ROOT = pathlib.Path(__file__).resolve().parents[1]
GRAPH = ROOT / 'scripts' / 'graph.sh'


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie has exited; only its parent has not reaped it yet.
    stat = pathlib.Path(f'/proc/{pid}/stat').read_text()
    return stat.split(')')[-1].split()[0] != 'Z'


def _group_members(pgid: int) -> list:
    members = []
    for d in pathlib.Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                fields = (d / 'stat').read_text().split(')')[-1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != 'Z':
                members.append(int(d.name))
    return members


def _started_pids(proc: subprocess.Popen, n: int, timeout: float = 30.0) -> list:
    pids, deadline = [], time.monotonic() + timeout
    while len(pids) < n and time.monotonic() < deadline:
        line = proc.stderr.readline()
        if 'started' in line:
            pids.append(int(line.rsplit('pid ', 1)[1].rstrip(')\n')))
    assert len(pids) == n, f'only {len(pids)} of {n} children started'
    return pids


def test_sigterm_stops_every_child_and_grandchild():
    """SIGTERM to graph.sh stops all children and whatever they spawned; exit status 0."""
    proc = subprocess.Popen(
        ['bash', str(GRAPH), '--chair', 'none', '--only', 'none',
         '--extra', 'sleep 300 & sleep 300; wait', '--extra', 'sleep 301'],
        stderr=subprocess.PIPE, text=True)
    pids = _started_pids(proc, 2)
    deadline = time.monotonic() + 5
    while len(_group_members(pids[0])) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(_group_members(pids[0])) == 3, 'child 0 should be a shell with two sleeps'
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 0
    for pid in pids:
        assert not _alive(pid)
        assert _group_members(pid) == [], f'orphans left in process group {pid}'


def test_dead_child_is_named_and_fails_the_graph():
    """A child that dies with an error stops the others; graph.sh exits non-zero naming it."""
    proc = subprocess.Popen(
        ['bash', str(GRAPH), '--chair', 'none', '--only', 'none',
         '--extra', 'sleep 0.5; exit 7', '--extra', 'sleep 300'],
        stderr=subprocess.PIPE, text=True)
    pids = _started_pids(proc, 2)
    rc = proc.wait(timeout=30)
    err = proc.stderr.read()
    assert rc == 1
    assert 'node extra0 died (exit 7)' in err
    assert not _alive(pids[1])


def test_rejects_bad_arguments():
    """Unknown chair modes and domain ids are refused before anything starts."""
    for args, msg in ((['--chair', 'wheel'], '--chair must be'),
                      (['--domain', '999'], '--domain must be')):
        out = subprocess.run(['bash', str(GRAPH), '--only', 'none', *args], capture_output=True,
                             text=True, timeout=30)
        assert out.returncode == 2 and msg in out.stderr


def test_signal_while_stopping_after_a_death_keeps_the_failure():
    """A SIGTERM that arrives while graph.sh stops the graph after a death must not exit 0."""
    proc = subprocess.Popen(
        ['bash', str(GRAPH), '--chair', 'none', '--only', 'none',
         '--extra', 'sleep 0.3; exit 7', '--extra', "trap '' INT TERM; sleep 300"],
        stderr=subprocess.PIPE, text=True)
    _started_pids(proc, 2)
    deadline = time.monotonic() + 20
    line = ''
    while 'died' not in line and time.monotonic() < deadline:
        line = proc.stderr.readline()
    assert 'node extra0 died (exit 7)' in line
    proc.send_signal(signal.SIGTERM)   # the stubborn child is still being stopped
    assert proc.wait(timeout=30) == 1


def test_real_graph_starts_every_node_and_leaves_none_after_sigterm(spinner, tmp_path):
    """The project's graph (chair: sim) comes up, its topics flow, and SIGTERM stops every node."""
    from nav_msgs.msg import Odometry
    from rclpy.node import Node

    from headchair_msgs.msg import HeadAngles

    probe = spinner.add(Node('graph_probe', context=spinner.context))
    got = {'head': 0, 'odom': 0}
    probe.create_subscription(HeadAngles, '/headchair/head',
                              lambda m: got.__setitem__('head', got['head'] + 1), 10)
    probe.create_subscription(Odometry, '/odom',
                              lambda m: got.__setitem__('odom', got['odom'] + 1), 10)
    proc = subprocess.Popen(
        ['bash', str(GRAPH), '--domain', os.environ['ROS_DOMAIN_ID'], '--chair', 'sim',
         '--log-dir', str(tmp_path), '--node-args', 'camera_node=-p source:=render -p loop:=true'],
        stderr=subprocess.PIPE, text=True)
    try:
        pids = _started_pids(proc, 6)
        assert spinner.spin_until(lambda: got['head'] >= 10 and got['odom'] >= 10, 60.0), \
            f'graph did not flow: {got}; logs: ' + ' | '.join(
                p.read_text()[-300:] for p in sorted(tmp_path.glob('*.log')))
        expected = {'camera_node', 'vision_node', 'fusion_node', 'kinematic_node',
                    'dynamic_node', 'sim_node'}
        assert spinner.spin_until(
            lambda: expected <= {n for n, _ in probe.get_node_names_and_namespaces()}, 10.0)
    finally:
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=60)
    assert rc == 0, proc.stderr.read()
    for pid in pids:
        assert not _alive(pid)
        assert _group_members(pid) == [], f'orphans left in process group {pid}'


CHAIN = ('camera_node', 'vision_node', 'fusion_node', 'kinematic_node', 'dynamic_node',
         'driver_node')


def _fake_venv(tmp_path: pathlib.Path, executables) -> pathlib.Path:
    """A venv whose node executables only leave a trace that they ran, then sleep."""
    (tmp_path / 'bin').mkdir()
    for exe in executables:
        script = tmp_path / 'bin' / exe
        script.write_text(f'#!/bin/sh\ntouch {tmp_path}/ran.{exe}\nexec sleep 300\n')
        script.chmod(0o755)
    return tmp_path


def test_real_chair_refuses_a_missing_node_and_starts_nothing(tmp_path):
    """--chair serial:PATH with vision_node not installed, or with --only leaving nodes out.

    Exit 2 naming each missing node, and no node (not even the driver) was started.
    """
    venv = _fake_venv(tmp_path, [n for n in CHAIN if n != 'vision_node'])
    env = {k: v for k, v in os.environ.items() if k != 'HEADCHAIR_VENV'}
    env['HEADCHAIR_VENV'] = str(venv)
    env['PATH'] = '/usr/bin:/bin'  # no ros2 CLI: the venv decides what is installed
    for extra, missing in (([], ['headchair_vision/vision_node (not installed']),
                           (['--only', 'driver_node,dynamic_node'],
                            ['camera_node (left out', 'kinematic_node (left out'])):
        out = subprocess.run(['bash', str(GRAPH), '--chair', 'serial:/dev/ttyUSB9', *extra],
                             capture_output=True, text=True, timeout=30, env=env)
        assert out.returncode == 2, out.stderr
        assert 'refusing to start a real chair' in out.stderr
        for name in missing:
            assert name in out.stderr, out.stderr
        assert 'started' not in out.stderr
        assert not list(tmp_path.glob('ran.*'))


def test_real_chair_starts_when_the_whole_chain_is_installed(tmp_path):
    """The same check lets a complete install through: all six nodes start, SIGTERM stops them."""
    venv = _fake_venv(tmp_path, CHAIN)
    env = dict(os.environ, HEADCHAIR_VENV=str(venv), PATH='/usr/bin:/bin')
    proc = subprocess.Popen(['bash', str(GRAPH), '--chair', 'serial:/dev/ttyUSB9'],
                            stderr=subprocess.PIPE, text=True, env=env)
    pids = _started_pids(proc, len(CHAIN))
    want = sorted(f'ran.{n}' for n in CHAIN)
    deadline = time.monotonic() + 10
    while sorted(p.name for p in tmp_path.glob('ran.*')) != want and time.monotonic() < deadline:
        time.sleep(0.05)
    assert sorted(p.name for p in tmp_path.glob('ran.*')) == want
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 0
    assert not any(_alive(pid) for pid in pids)
