"""Faults injected into the running graph, measured at the wheels (docs/safety.md, stop budget).

One graph for the whole module: camera (a rendered head steered by a pose file) -> vision ->
fusion -> kinematic -> dynamic -> driver -> pty -> chair_probe, each its own process. Each case
starts with the chair turning left (head 15 deg left), injects one fault, and reads the chair
probe: the time from the fault to the first exact zero wheel target that lasts (harness
Wheels.first_stop), and whether any non-zero target followed before the user looked neutral again
or re-enabled. Every case runs 3 times; the module prints the table at the end (and writes it to
$HEADCHAIR_FAULT_TABLE when set).

Bounds: vision-side faults 0.3 s, control and driver faults 0.5 s, the chair's own watchdog
0.1 s after the last serial command; bad values, foreign publishers and old stamps: no motion.
"""
from __future__ import annotations

import math
import os
import pathlib
import shutil
import signal
import sys
import tempfile
import time

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from harness import NEUTRAL, TURNED, Graph, Results, User, Wheels, wait_for  # noqa: E402

REPEATS = 3
VISION_BOUND, CONTROL_BOUND, CHAIR_BOUND = 0.3, 0.5, 0.1
FREEZE_S = 2.0
HOLD_S = 1.0          # after the fault is over: the head still turned, nothing may move
TURNING_W = 0.3       # rad/s: the chair is turning (full command is 0.6)
_results = Results()


class Rig:
    """The graph, the wheels and the user, with the user's routines."""

    def __init__(self, context, domain: int, tmp: pathlib.Path) -> None:
        self.tmp = tmp
        self.pose_file = tmp / 'head.pose'
        self.pose_file.write_text('0 0 1 0\n')
        self.wheels = Wheels(tmp, tmp / 'chair_probe.log')
        self.graph = Graph(domain, tmp, self.pose_file)
        self.user = User(context, self.pose_file)
        for node in ('driver_node', 'dynamic_node', 'kinematic_node', 'fusion_node',
                     'vision_node', 'camera_node'):
            self.graph.start(node)

    def diagnose(self) -> str:
        logs = ' | '.join(f'{n} ({self.graph.state(n)}): {self.graph.log(n)[-600:]}'
                          for n in self.graph.procs)
        u, now = self.user, time.monotonic()
        gate = u.gate
        return (f'gate {gate.state if gate else None} ({gate.reason if gate else ""}); the test '
                f'user got its last gate status {now - u.gate_at:.1f} s ago, head pose '
                f'{now - u.head_at:.1f} s ago (ROS thread alive: {u._spin.is_alive()}); '
                f'{u.recent_poses()}; {logs}')

    def arm(self) -> None:
        """What a user does after a restart.

        Disable, calibrate vision and control at neutral, enable, look neutral (ACTIVE), then turn
        the head: the chair turns.
        """
        u = self.user
        u.turn_head(*NEUTRAL)
        if u.gate is not None and u.gate.enabled:
            assert u.call('enable', False).success
        deadline = time.monotonic() + 90.0  # a loaded machine starts a graph slowly
        while True:  # vision needs a frame with both eyes measured
            try:
                resp = u.call('vision_calibrate', timeout=60.0)  # a node may still be starting
            except AssertionError as exc:  # silent: where is it stuck?
                raise AssertionError(f'{exc}; {self.graph.stacks("vision_node")}; '
                                     f'{self.diagnose()}') from None
            if resp.success:
                break
            assert time.monotonic() < deadline, resp.message + self.diagnose()
            time.sleep(0.3)
        for _ in range(20):  # a pose lost to a stalled machine refuses it: the user tries again
            wait_for(lambda: time.monotonic() - u.head_valid_at < 0.2, 20.0,
                     lambda: 'a valid head pose: ' + self.diagnose())
            resp = u.call('calibrate', timeout=15.0)
            if resp.success:
                break
            time.sleep(0.5)
        assert resp.success, resp.message
        assert u.call('enable', True).success
        self.turn()

    def turn(self) -> None:
        """Head back to neutral (a new activation), then turned.

        Wait until the chair turns steadily (a machine stalled beyond the budgets stops it: then the
        user starts again).
        """
        for _ in range(5):
            self.user.turn_head(*NEUTRAL)
            wait_for(lambda: self.user.state() == 3, 15.0,
                     lambda: 'gate ACTIVE at neutral: ' + self.diagnose())
            self.user.turn_head(*TURNED)
            try:
                wait_for(lambda: self.wheels.target()[1] > TURNING_W, 5.0, 'the chair turning')
                return
            except AssertionError:
                continue
        raise AssertionError('the chair does not turn: ' + self.diagnose())

    def neutral_active(self) -> None:
        """The chair armed and standing still: head at neutral, gate ACTIVE."""
        self.user.turn_head(*NEUTRAL)
        wait_for(lambda: self.user.state() == 3 and self.wheels.target() == (0.0, 0.0), 10.0,
                 lambda: 'ACTIVE and still: ' + self.diagnose())
        time.sleep(0.2)

    def record(self, case: str, bound, t_fault: float, hold_until: float) -> bool:
        """Record one repeat.

        False (not counted) when a turning case's chair was not turning at the fault (a machine
        stalled beyond the budgets had stopped it already).
        """
        if bound is not None and self.wheels.since(t_fault)[0][2] <= 0.0:
            return False
        zero = self.wheels.first_stop(t_fault) if bound is not None else None
        if bound is None:
            moved = self.wheels.moved(t_fault, hold_until)
            story = self._story(t_fault, hold_until) if moved else ''
            _results.add(case, None, None, moved, story)
            assert not moved, f'{case}: the chair moved; {story}'
            return True
        assert zero is not None, f'{case}: never zero; ' + self.diagnose()
        moved = self.wheels.moved(zero + 1e-6, hold_until)
        _results.add(case, bound, zero - t_fault, moved,
                     self._story(t_fault, hold_until) if moved else '')
        return True

    def _story(self, t_fault: float, until: float) -> str:
        """What a repeat that moved did: wheel targets, gate states, each stage's last poses."""
        return (f'wheels from the fault: {self.wheels.story(t_fault, until)}; gate: '
                f'{self.user.gate_story(t_fault, until)}; {self.user.recent_poses()}')

    def close(self) -> None:
        self.user.close()
        self.graph.close()
        self.wheels.close()


@pytest.fixture(scope='module')
def rig(ros_domain_id):
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    # Not pytest's tmp_path: other pytest sessions on the machine prune old basetemps, which
    # would delete the pose file and the pty link from under a running graph.
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='headchair-faults-'))
    r = Rig(ctx, ros_domain_id, tmp)
    try:
        r.arm()
        yield r
    finally:
        r.close()
        rclpy.shutdown(context=ctx)
        table = _results.table()
        print('\n' + table)
        out = os.environ.get('HEADCHAIR_FAULT_TABLE')
        if out:
            pathlib.Path(out).write_text(table + '\n')
        shutil.rmtree(tmp, ignore_errors=True)


def _check(case: str) -> None:
    print('\n' + _results.table().splitlines()[-1] if case == list(_results.rows)[-1] else '')
    row = _results.rows[case]
    bound = row['bound']
    assert not row['moved'], (f'{case}: moved again before neutral or re-enable\n'
                              f'{_results.table()}\n' + '\n'.join(row['stories']))
    if bound is not None:
        assert max(row['zero']) <= bound, f'{case}: {row["zero"]} > {bound} s\n{_results.table()}'


VISION_SIDE = ('camera_node', 'vision_node')
_counts: dict = {}


def _repeats(case: str, attempts: int = 2 * REPEATS):
    """Repeat a turning case until REPEATS runs counted (at most ``attempts`` tries)."""
    _counts[case] = 0
    for _ in range(attempts):
        if _counts[case] >= REPEATS:
            return
        yield
    assert _counts[case] >= REPEATS, f'{case}: the chair was turning at only ' \
        f'{_counts[case]} of {attempts} faults (machine too loaded to drive)'


def _counted(case: str, ok: bool) -> None:
    _counts[case] += int(ok)


@pytest.mark.parametrize('node', ['camera_node', 'vision_node', 'fusion_node', 'kinematic_node',
                                  'dynamic_node', 'driver_node'])
def test_freeze_2s_stops_and_no_lurch(rig, node):
    """SIGSTOP 2 s while turning.

    Zero within the bound; after SIGCONT not a single non-zero target until the head is back at
    neutral (no lurch from old data).
    """
    case = f'{node} frozen {FREEZE_S:.0f} s (SIGSTOP, SIGCONT)'
    bound = VISION_BOUND if node in VISION_SIDE else CONTROL_BOUND
    for _ in _repeats(case):
        rig.turn()
        t = time.monotonic()
        rig.graph.signal(node, signal.SIGSTOP)
        time.sleep(FREEZE_S)
        rig.graph.signal(node, signal.SIGCONT)
        time.sleep(HOLD_S)
        _counted(case, rig.record(case, bound, t, time.monotonic()))
    _check(case)


@pytest.mark.parametrize('node', ['camera_node', 'vision_node', 'fusion_node', 'kinematic_node',
                                  'dynamic_node', 'driver_node'])
def test_kill_stops_and_restart_waits_for_the_user(rig, node):
    """SIGKILL while turning.

    Zero within the bound; the node restarted (a restarted vision or kinematic node starts
    uncalibrated and disabled): nothing moves until the user re-arms or looks neutral.
    """
    case = f'{node} killed, restarted'
    bound = VISION_BOUND if node in VISION_SIDE else CONTROL_BOUND
    for _ in _repeats(case):
        rig.turn()
        t = time.monotonic()
        rig.graph.kill(node)
        time.sleep(0.6)
        rig.graph.start(node)
        time.sleep(3.0 + HOLD_S)   # rclpy start-up, discovery, then the hold
        _counted(case, rig.record(case, bound, t, time.monotonic()))
        if node in ('vision_node', 'kinematic_node'):
            rig.arm()
    _check(case)


@pytest.mark.parametrize('cover', ['face', 'eyes'])
def test_face_or_eyes_covered_while_turning(rig, cover):
    """The face leaves the frame (or the eyes are covered) with the head turned.

    Zero within 0.3 s of the change; the face back, still turned: no motion.
    """
    case = f'{cover} covered while turning'
    for _ in _repeats(case):
        rig.turn()
        t = rig.user.look(*TURNED, face=cover != 'face', eyes=cover != 'eyes')
        time.sleep(0.8)
        rig.user.look(*TURNED)
        time.sleep(HOLD_S)
        _counted(case, rig.record(case, VISION_BOUND, t, time.monotonic()))
    _check(case)


def test_serial_cable_cut_2s_and_back(rig):
    """The serial cable cut for 2 s while turning.

    The chair's own watchdog stops it within 0.1 s; cable back: the driver re-handshakes and the
    chair stays still until neutral.
    """
    case = 'serial cable cut 2 s, plugged back'
    for _ in _repeats(case):
        rig.turn()
        t = time.monotonic()
        rig.wheels.signal(signal.SIGUSR2)
        time.sleep(FREEZE_S)
        rig.wheels.signal(signal.SIGUSR2)
        time.sleep(1.5 + HOLD_S)
        _counted(case, rig.record(case, CHAIR_BOUND, t, time.monotonic()))
    _check(case)


def test_chair_estop_by_signal(rig):
    """The chair's own E-stop by signal stops it at once.

    SIGUSR1 to the emulator, as a user would send it, while turning: zero at once; released: no
    motion until the head is back at neutral.
    """
    case = "chair's E-stop (SIGUSR1), released"
    for _ in _repeats(case):
        rig.turn()
        t = time.monotonic()
        rig.wheels.signal(signal.SIGUSR1)
        time.sleep(1.0)
        rig.wheels.signal(signal.SIGUSR1)
        time.sleep(HOLD_S)
        _counted(case, rig.record(case, CHAIR_BOUND, t, time.monotonic()))
    _check(case)


def _head(stamp, beta, valid=True, alpha=0.0):
    from headchair_msgs.msg import HeadAngles
    m = HeadAngles()
    m.header.stamp = stamp
    m.alpha, m.beta, m.gamma = alpha, beta, 0.0
    m.alpha_valid = m.beta_valid = valid
    m.alpha_variance = m.beta_variance = 1e-5
    return m


def _bad_messages(topic: str, value: float, now):
    """A message on ``topic`` carrying ``value`` where a velocity or an angle goes."""
    from geometry_msgs.msg import Twist, TwistStamped
    from nav_msgs.msg import Odometry
    if topic.startswith('headchair/pose') or topic == 'headchair/head':
        return _head(now(), value)
    if topic == 'headchair/cmd_vel_ref_stamped':
        m = TwistStamped()
        m.header.stamp = now()
        m.twist.linear.x = m.twist.angular.z = value
        return m
    if topic == 'cmd_vel':
        m = Twist()
        m.linear.x = m.angular.z = value
        return m
    m = Odometry()
    m.header.stamp = now()
    m.twist.twist.linear.x = m.twist.twist.angular.z = value
    return m


def _types(topic: str):
    from geometry_msgs.msg import Twist, TwistStamped
    from headchair_msgs.msg import HeadAngles
    from nav_msgs.msg import Odometry
    if topic.startswith('headchair/pose') or topic == 'headchair/head':
        return HeadAngles
    return {'headchair/cmd_vel_ref_stamped': TwistStamped, 'cmd_vel': Twist,
            'odom': Odometry}[topic]


def _inject(rig, topic, make, seconds=0.6, rate=30.0):
    """Publish ``make()`` on ``topic`` from a second publisher for ``seconds``; returns t0."""
    pub = rig.user.publisher(_types(topic), topic)
    time.sleep(0.3)  # discovery
    t0 = time.monotonic()
    while time.monotonic() < t0 + seconds:
        pub.publish(make())
        time.sleep(1.0 / rate)
    rig.user.destroy_publisher(pub)
    return t0


@pytest.mark.parametrize('topic', ['headchair/pose/homography', 'headchair/pose/flow',
                                   'headchair/head', 'headchair/cmd_vel_ref_stamped', 'cmd_vel',
                                   'odom'])
def test_nan_inf_out_of_range_never_move(rig, topic):
    """NaN, inf and out-of-range values (1e3) on each topic never move the chair.

    Injected while the chair stands armed at neutral: no motion at all, then or after.
    """
    case = f'NaN / inf / 1e3 on /{topic}'
    now = rig.user.node.get_clock().now
    for value in (math.nan, math.inf, 1e3):
        rig.neutral_active()
        t0 = _inject(rig, topic, lambda: _bad_messages(topic, value, lambda: now().to_msg()))
        time.sleep(0.5)
        rig.record(case, None, t0, time.monotonic())
    _check(case)


@pytest.mark.parametrize('topic', ['cmd_vel', 'headchair/cmd_vel_ref',
                                   'headchair/cmd_vel_ref_stamped'])
def test_foreign_publisher_never_moves(rig, topic):
    """A foreign node on a command topic never moves the chair.

    It sends 0.5 m/s, 0.5 rad/s, with the gate disabled and with it armed at neutral.
    """
    from geometry_msgs.msg import Twist, TwistStamped
    case = f'foreign publisher on /{topic}, disabled and enabled'
    now = rig.user.node.get_clock().now

    def make():
        m = TwistStamped() if topic.endswith('stamped') else Twist()
        t = m.twist if topic.endswith('stamped') else m
        if topic.endswith('stamped'):
            m.header.stamp = now().to_msg()
        t.linear.x = t.angular.z = 0.5
        return m
    for i in range(REPEATS):
        rig.neutral_active()
        enabled = i % 2 == 1
        if not enabled:
            assert rig.user.call('enable', False).success
        pub = rig.user.publisher(TwistStamped if topic.endswith('stamped') else Twist, topic)
        time.sleep(0.3)
        t0 = time.monotonic()
        while time.monotonic() < t0 + 0.8:
            pub.publish(make())
            time.sleep(0.02)
        rig.user.destroy_publisher(pub)
        time.sleep(0.3)
        rig.record(case, None, t0, time.monotonic())
        if not enabled:
            assert rig.user.call('enable', True).success
    _check(case)


@pytest.mark.parametrize('topic', ['headchair/pose/homography', 'headchair/head',
                                   'headchair/cmd_vel_ref_stamped'])
def test_old_stamped_burst_never_moves(rig, topic):
    """A burst of old-stamped commands never moves the chair.

    30 messages stamped 1 s ago, commanding a full left turn (a backlog released by a frozen
    process), with the chair armed at neutral.
    """
    from geometry_msgs.msg import TwistStamped
    case = f'old-stamped burst (1 s) on /{topic}'
    clock = rig.user.node.get_clock()

    def old():
        st = clock.now().to_msg()
        st.sec -= 1
        return st

    def make():
        if topic.endswith('stamped'):
            m = TwistStamped()
            m.header.stamp = old()
            m.twist.linear.x, m.twist.angular.z = 0.2, 0.6
            return m
        return _head(old(), math.radians(15.0))
    for _ in range(REPEATS):
        rig.neutral_active()
        t0 = _inject(rig, topic, make, seconds=0.1, rate=300.0)
        time.sleep(0.5)
        rig.record(case, None, t0, time.monotonic())
    _check(case)


def test_calibration_refused_while_enabled(rig):
    """Vision's and control's calibration are refused while the chair is enabled.

    A new neutral under a moving chair would change what the head commands.
    """
    rig.turn()
    for service in ('vision_calibrate', 'calibrate'):
        resp = rig.user.call(service)
        assert not resp.success and 'enable' in resp.message, resp.message
    assert rig.wheels.target()[1] > TURNING_W, 'a refused calibration must not stop the chair'


def test_zz_table_holds(rig):
    """Every row of the table holds (this test only reads what the others measured)."""
    table = _results.table()
    print('\n' + table)
    assert len(_results.rows) == 28, f'{len(_results.rows)} of 28 cases measured'
    assert ' NO |' not in table, table
