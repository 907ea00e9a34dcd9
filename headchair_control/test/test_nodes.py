"""Graph tests: the real kinematic_node and dynamic_node driving the Eq. 29 chair, with numbers."""
import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from headchair_msgs.msg import ControlStatus
from std_msgs.msg import Bool

D = math.radians
U_MAX, W_MAX = 0.2, 0.6                 # dynamic_node defaults (config/dynamic_node.yaml)
ACC = {'u': (0.5, 2.0), 'w': (1.5, 10.0)}  # (accel, decel) defaults


def assert_limits(cmds):
    """Every /cmd_vel seen is inside the velocity bounds and the rate limits.

    Changes between consecutive messages stay inside the rate limits over the time between them
    (plus one 20 ms tick of delivery jitter: the node limits per elapsed tick time, and a late
    tick may carry a bigger step).
    """
    assert cmds
    for (_, u, w) in cmds:
        assert 0.0 <= u <= U_MAX + 1e-9 and abs(w) <= W_MAX + 1e-9
    for (t0, u0, w0), (t1, u1, w1) in zip(cmds, cmds[1:]):
        dt = (t1 - t0) + 0.02
        assert abs(u1) - abs(u0) <= ACC['u'][0] * dt + 1e-9
        assert abs(u0) - abs(u1) <= ACC['u'][1] * dt + 1e-9 or u1 == 0.0
        assert abs(w1) - abs(w0) <= ACC['w'][0] * dt + 1e-9
        assert abs(w0) - abs(w1) <= ACC['w'][1] * dt + 1e-9 or w1 == 0.0


def test_no_motion_before_calibration_and_enable_then_drive(graph):
    """Full session: nothing moves until calibrated+enabled+neutral; left/right/forward/back."""
    rig, sp = graph.rig, graph.spinner
    t0 = time.monotonic()
    graph.head(D(15), D(20), seconds=0.5)                      # forward + left, uncalibrated
    resp = graph.call(rig.enable, True)
    assert not resp.success and 'calibrate' in resp.message
    graph.head(0.0, 0.0)
    assert graph.call(rig.calibrate).success
    graph.head(D(15), D(20), seconds=0.5)                      # calibrated, not enabled
    assert graph.state() == ControlStatus.STATE_DISABLED
    assert graph.call(rig.enable, True).success
    graph.head(D(15), D(20), seconds=0.5)                      # enabled, head not near neutral
    assert graph.state() == ControlStatus.STATE_WAIT_NEUTRAL
    assert all(u == 0.0 and w == 0.0 for _, u, w in rig.cmds_since(t0))
    assert abs(rig.pose.x) < 1e-9 and abs(rig.pose.psi) < 1e-9

    graph.head(D(1), 0.0, seconds=0.2)                         # neutral: ACTIVE, still no motion
    assert graph.state() == ControlStatus.STATE_ACTIVE and rig.pose.u == pytest.approx(0.0)
    graph.head(D(10), 0.0)                                     # forward: u rises to V = 0.1
    assert sp.spin_until(lambda: rig.pose.u > 0.095, 3.0), rig.pose.u
    graph.head(D(10), 0.0, seconds=0.5)
    assert rig.pose.u == pytest.approx(0.1, abs=0.003)
    recent = rig.cmd_stamps[-10:]                              # camera stamps carried through
    assert recent and all(s in rig.head_stamps for s in recent)
    graph.head(0.0, D(10), seconds=1.0)                        # head left (pitch 0: still going)
    assert rig.cmds[-1][2] > 0.3 and rig.pose.omega > 0.3
    graph.head(0.0, D(-10), seconds=1.0)                       # head right
    assert rig.cmds[-1][2] < -0.3 and rig.pose.omega < -0.3
    graph.head(D(-5), 0.0)                                     # head back: u falls to 0
    assert sp.spin_until(lambda: rig.cmds[-1][1] == 0.0 and rig.cmds[-1][2] == 0.0, 0.5)
    assert sp.spin_until(lambda: abs(rig.pose.u) < 0.005, 3.0), rig.pose.u
    assert_limits(rig.cmds)


@pytest.mark.parametrize('loss', ['silent', 'invalid', 'nan_with_valid_flags'])
def test_face_loss_zero_within_0_3_s(graph, loss):
    """Face lost while turning left and forward: /cmd_vel exactly zero <= 0.3 s after the last pose.

    Motion resumes only after the head passes near neutral.
    """
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(D(10), D(15), seconds=1.5)
    assert rig.cmds[-1][1] > 0.05 and rig.cmds[-1][2] > 0.3
    rig.head = {'silent': None, 'invalid': (math.nan, math.nan, False),
                'nan_with_valid_flags': (math.nan, 0.1, True)}[loss]
    last_valid = rig.last_valid_pub
    assert sp.spin_until(lambda: rig.cmds[-1][0] > last_valid + 0.5, 2.0)
    zero_t = next(t for t, u, w in rig.cmds_since(last_valid) if u == 0.0 and w == 0.0)
    assert zero_t - last_valid <= 0.3, f'zero after {zero_t - last_valid:.3f} s'
    after = rig.cmds_since(zero_t)
    assert all(u == 0.0 and w == 0.0 for _, u, w in after)
    graph.head(D(10), D(15), seconds=0.5)                      # face back, head still turned
    assert all(u == 0.0 and w == 0.0 for _, u, w in rig.cmds_since(zero_t))
    graph.head(0.0, 0.0, seconds=0.2)
    assert graph.state() == ControlStatus.STATE_ACTIVE
    assert_limits(rig.cmds)


def test_estop_zero_at_once_and_disabled_until_enabled(graph):
    """Estop: the next /cmd_vel is zero (< 50 ms); released: still zero until enable again."""
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(D(10), D(15), seconds=1.0)
    assert rig.cmds[-1][2] > 0.3
    t = time.monotonic()
    rig.estop_pub.publish(Bool(data=True))
    assert sp.spin_until(lambda: rig.cmds[-1][0] > t and rig.cmds[-1][1:] == (0.0, 0.0), 0.5)
    assert rig.cmds[-1][0] - t < 0.05
    assert sp.spin_until(lambda: graph.state() == ControlStatus.STATE_ESTOP, 0.5)
    assert all(c[1:] == (0.0, 0.0) for c in rig.cmds_since(rig.cmds[-1][0]))
    assert not graph.call(rig.enable, True).success
    rig.estop_pub.publish(Bool(data=False))
    graph.head(0.0, 0.0, seconds=0.3)
    graph.head(D(10), D(15), seconds=0.5)
    assert graph.state() == ControlStatus.STATE_DISABLED
    assert all(c[1:] == (0.0, 0.0) for c in rig.cmds_since(t + 0.05))
    assert graph.call(rig.enable, True).success


def test_nan_odometry_zero_at_once_with_error(graph):
    """NaN in /odom: /cmd_vel zero at the next tick; status and /diagnostics say why (ERROR)."""
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(D(10), D(15), seconds=1.0)
    t = time.monotonic()
    rig.odom_override = (math.nan, 0.0)
    assert sp.spin_until(lambda: rig.cmds[-1][0] > t and rig.cmds[-1][1:] == (0.0, 0.0), 0.2)
    assert rig.cmds[-1][0] - t < 0.1
    assert sp.spin_until(lambda: 'non-finite odometry' in rig.status[-1].reason, 0.5)
    assert rig.status[-1].state == ControlStatus.STATE_STOPPING
    assert sp.spin_until(lambda: any(
        st.level == DiagnosticStatus.ERROR and 'non-finite odometry' in st.message
        for d in rig.diagnostics for st in d.status), 0.5)
    rig.odom_override = None
    sp.spin_for(0.2)
    assert_limits(rig.cmds)


def test_stale_odometry_zero_after_0_5_s(graph):
    """/odom stops: /cmd_vel keeps tracking for < 0.5 s, then exactly zero (by 0.56 s)."""
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(D(10), D(15), seconds=1.0)
    rig.plant_on = False
    t = time.monotonic()
    assert sp.spin_until(lambda: rig.cmds[-1][1:] == (0.0, 0.0), 1.0)
    assert 0.45 <= rig.cmds[-1][0] - t <= 0.56 + 0.02
    assert sp.spin_until(lambda: '/odom stale' in rig.status[-1].reason, 0.5)


def test_kinematic_node_dies_ramp_to_zero(graph):
    """The reference stops (kinematic_node gone): /cmd_vel ramps to zero within 0.2 s + ramp."""
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(D(10), D(15), seconds=1.0)
    w0 = rig.cmds[-1][2]
    graph.spinner.executor.remove_node(graph.kin)
    t = time.monotonic()
    assert sp.spin_until(lambda: rig.cmds[-1][1:] == (0.0, 0.0), 1.0)
    assert rig.cmds[-1][0] - t <= 0.2 + w0 / ACC['w'][1] + 0.06
    reason = rig.status[-1].reason
    assert 'reference' in reason or 'gate heartbeat' in reason, reason
    graph.spinner.executor.add_node(graph.kin)
    assert_limits(rig.cmds)


def test_calibration_refused_when_head_moves_or_is_missing(graph):
    """/headchair/calibrate refuses with the reason; the gate stays uncalibrated (no motion)."""
    rig = graph.rig
    rig.head = None
    resp = graph.call(rig.calibrate)
    assert not resp.success and 'no valid head pose' in resp.message
    phase = {'b': 0.0}

    def moving_head():
        phase['b'] += D(1.0)
        rig.head = (0.0, phase['b'], True)
    timer = rig.create_timer(1.0 / 30.0, moving_head)
    resp = graph.call(rig.calibrate)
    rig.destroy_timer(timer)
    assert not resp.success and 'head moved' in resp.message
    graph.head(0.0, 0.0, valid=False)
    resp = graph.call(rig.calibrate)
    assert not resp.success and 'face lost' in resp.message
    assert graph.state() == ControlStatus.STATE_UNCALIBRATED
    assert not graph.call(rig.enable, True).success


@pytest.mark.parametrize('graph', [{'camera_mount': 'world'}], indirect=True)
def test_world_mount_turns_to_face_the_head_heading_and_stops(graph):
    """camera_mount=world: head 30 deg left -> the chair turns left to ~26 deg, then stops.

    It turns until psi is within the 4 deg dead zone of 30 deg, and then stops turning. The
    chair's inertia and the loop's latency carry it on a little (up to 28 deg on an idle machine,
    28.1 on a loaded CI machine), but never as far as where the head points.
    """
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(0.0, D(30))
    assert sp.spin_until(lambda: rig.cmds[-1][2] > 0.3, 1.0)
    assert sp.spin_until(lambda: abs(rig.cmds[-1][2]) < 1e-3 and rig.pose.psi > D(20), 5.0)
    sp.spin_for(1.0)
    assert D(24) < rig.pose.psi < D(30), math.degrees(rig.pose.psi)
    assert abs(rig.pose.omega) < 0.01
    assert_limits(rig.cmds)
