"""The gate's contract with the stages after it, on the real nodes.

Heartbeat, activation, stamps, calibration while enabled, foreign references, a stalled control
loop.
"""
import math
import time

from geometry_msgs.msg import Twist, TwistStamped
from headchair_msgs.msg import ControlStatus
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from headchair_common.stamps import stamp_to_seconds as stamp_s
from headchair_common.qos import command_qos

D = math.radians


def test_heartbeat_at_20_hz_with_activation_and_calibration_refused_while_enabled(graph):
    """gate_status beats >= 20 Hz, stamped now.

    ACTIVE carries active_since and a count that grows on every entry; /headchair/calibrate is
    refused while enabled, with the reason.
    """
    rig, sp = graph.rig, graph.spinner
    beats = []
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rig.create_subscription(ControlStatus, '/headchair/gate_status',
                            lambda m: beats.append((time.time(), m)), qos)
    graph.arm()
    sp.spin_for(1.0)
    recent = [b for b in beats if b[0] > time.time() - 0.9]
    assert len(recent) >= 0.8 * 20 * 0.9, f'{len(recent)} beats in 0.9 s'
    now, last = beats[-1]
    assert abs(now - stamp_s(last.header.stamp)) < 0.1
    assert last.state == ControlStatus.STATE_ACTIVE and last.activation == 1
    since = stamp_s(last.active_since)
    assert 0.0 < now - since < 3.0
    resp = graph.call(rig.calibrate)
    assert not resp.success and 'enable' in resp.message
    rig.head = (math.nan, math.nan, False)
    assert sp.spin_until(lambda: beats[-1][1].state == ControlStatus.STATE_WAIT_NEUTRAL, 1.0)
    assert stamp_s(beats[-1][1].active_since) == 0.0
    graph.head(0.0, 0.0, seconds=0.3)
    assert beats[-1][1].state == ControlStatus.STATE_ACTIVE and beats[-1][1].activation == 2
    assert stamp_s(beats[-1][1].active_since) > since


def test_foreign_plain_twist_on_cmd_vel_ref_never_moves(graph):
    """A foreign plain Twist on /headchair/cmd_vel_ref never moves the chair.

    0.5 m/s, gate ACTIVE with the head neutral and then disabled: /cmd_vel stays exactly zero
    (dynamic_node follows no plain Twist).
    """
    rig, sp = graph.rig, graph.spinner
    pub = rig.create_publisher(Twist, '/headchair/cmd_vel_ref', command_qos())
    graph.arm()
    graph.head(0.0, 0.0)
    t0 = time.monotonic()
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.5, 0.5
    for enabled in (True, False):
        if not enabled:
            assert graph.call(rig.enable, False).success
        for _ in range(25):
            pub.publish(msg)
            sp.spin_for(0.02)
    assert all(u == 0.0 and w == 0.0 for _, u, w in rig.cmds_since(t0 + 0.05))


def test_old_stamped_reference_burst_never_moves(graph):
    """A burst of kinematic_node's references 1 s old (a released backlog), gate ACTIVE: no motion.

    The burst comes from a stand-in that carries kinematic_node's name (any other publisher is
    refused as foreign before its stamps are looked at). The same burst stamped now does move
    the chair: the stamp is what stopped it.
    """
    from rclpy.node import Node

    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(0.0, 0.0, seconds=0.2)
    backlog = sp.add(Node('kinematic_node', context=sp.context))
    pub = backlog.create_publisher(TwistStamped, '/headchair/cmd_vel_ref_stamped', command_qos())
    assert sp.spin_until(lambda: pub.get_subscription_count() > 0, 2.0)

    def burst(age_s: float) -> float:
        t0 = time.monotonic()
        for _ in range(20):
            msg = TwistStamped()
            now = backlog.get_clock().now().nanoseconds - int(age_s * 1e9)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
            msg.twist.linear.x, msg.twist.angular.z = 0.2, 0.6
            pub.publish(msg)
            sp.spin_for(0.01)
        sp.spin_for(0.3)
        return t0

    t_old = burst(1.0)
    assert graph.state() == ControlStatus.STATE_ACTIVE
    assert all(u == 0.0 and w == 0.0 for _, u, w in rig.cmds_since(t_old))
    t_fresh = burst(0.0)
    assert any(w > 0.05 for _, _, w in rig.cmds_since(t_fresh)), 'a fresh burst must move it'


def test_stalled_control_loop_waits_for_a_new_activation(graph):
    """dynamic_node's loop does not run for 0.6 s while the chair turns.

    Afterwards it stays at zero with the head still turned (no lurch from what it last knew) until
    the head passes near neutral and the gate activates again.
    """
    rig, sp = graph.rig, graph.spinner
    graph.arm()
    graph.head(D(10), D(15), seconds=1.0)
    assert rig.cmds[-1][2] > 0.3
    sp.executor.remove_node(graph.dyn)
    sp.spin_for(0.6)
    t = time.monotonic()
    sp.executor.add_node(graph.dyn)
    sp.spin_for(0.8)
    assert rig.cmds_since(t) and all(w == 0.0 for _, _, w in rig.cmds_since(t + 0.05))
    graph.head(0.0, 0.0, seconds=0.3)
    graph.head(D(10), D(15))
    assert sp.spin_until(lambda: rig.cmds[-1][2] > 0.3, 2.0)
