"""sim_node against the model integrated offline, dead-man timeout, start pose."""
import math

import pytest
from headchair_msgs.msg import ChairState
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from headchair_driver.core.command_guard import MAX_RAMP_DT
from headchair_sim.core import ChairParams, ChairPose, step
from headchair_sim.sim_node import SimNode

A = 0.2


def _t(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _yaw(msg) -> float:
    q = msg.pose.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


@pytest.fixture
def sim(spinner):
    return spinner.add(SimNode(context=spinner.context, parameter_overrides=[
        Parameter('start_pose', value=[1.0, 2.0, 0.5]), Parameter('a', value=A)]))


def test_step_response_matches_the_model_integrated_offline(spinner, sim, cmd_source,
                                                            collector_factory):
    """From rest at the start pose, a ramped (0.5 m/s, 0.3 rad/s) step gives Eq. 28-29's path.

    The chair end ramps it at 1.0 m/s^2 and 3.0 rad/s^2 from the tick it is armed.
    """
    odom = collector_factory()
    cmd_source.create_subscription(Odometry, '/odom', odom, 200)
    assert spinner.spin_until(lambda: len(odom) >= 3, 3.0)
    first = odom.msgs[-1]
    assert (first.pose.pose.position.x, first.pose.pose.position.y, _yaw(first)) == pytest.approx(
        (1.0, 2.0, 0.5), abs=1e-9)
    assert first.header.frame_id == 'odom' and first.child_frame_id == 'base_link'
    cmd_source.command = (0.5, 0.3)
    assert spinner.spin_until(lambda: odom.last.twist.twist.linear.x > 0.3, 4.0)
    moving = next(i for i, m in enumerate(odom.msgs) if m.twist.twist.linear.x > 0.0)
    assert moving >= 2
    assert spinner.spin_until(lambda: len(odom) >= moving + 75, 4.0)  # 1.5 s of response
    start = odom.msgs[moving - 1]  # last sample at rest: the first armed command starts here
    assert start.twist.twist.linear.x == 0.0
    yaw = _yaw(start)
    pose = ChairPose(start.pose.pose.position.x + A * math.cos(yaw),
                     start.pose.pose.position.y + A * math.sin(yaw), yaw)
    params = ChairParams(a=A)
    t_prev, t = _t(odom.msgs[moving - 2]), _t(start)
    u = w = 0.0
    worst = 0.0
    for m in odom.msgs[moving:]:
        dt = min(t - t_prev, MAX_RAMP_DT)                      # the chair end's ramp
        u, w = min(0.5, u + 1.0 * dt), min(0.3, w + 3.0 * dt)
        pose = step(pose, u, w, _t(m) - t, params)
        t_prev, t = t, _t(m)
        x_axle, y_axle = pose.x - A * math.cos(pose.psi), pose.y - A * math.sin(pose.psi)
        err = max(abs(m.pose.pose.position.x - x_axle), abs(m.pose.pose.position.y - y_axle),
                  abs(math.remainder(_yaw(m) - pose.psi, 2 * math.pi)),
                  abs(m.twist.twist.linear.x - pose.u), abs(m.twist.twist.angular.z - pose.omega))
        worst = max(worst, err)
        assert worst < 1e-3, worst
    assert (u, w) == (0.5, 0.3)


def test_stale_cmd_vel_stops_the_simulated_chair(spinner, sim, cmd_source, collector_factory):
    """0.5 s without /cmd_vel: FAULT_CMD_TIMEOUT and the chair decelerates towards rest."""
    states = collector_factory()
    cmd_source.create_subscription(ChairState, '/headchair/chair_state', states, 200)
    cmd_source.command = (0.5, 0.0)
    assert spinner.spin_until(lambda: states.last is not None
                              and states.last.linear_velocity > 0.3, 4.0)
    assert states.last.link_state == ChairState.LINK_SIMULATED
    assert states.last.fault_flags == ChairState.FAULT_NONE
    cmd_source.command = None
    n = len(states)
    assert spinner.spin_until(lambda: states.last.fault_flags & ChairState.FAULT_CMD_TIMEOUT, 2.0)
    assert spinner.spin_until(lambda: states.last.linear_velocity < 0.05, 4.0)
    u = [s.linear_velocity for s in states.msgs[n:]]
    assert all(b <= a + 1e-12 for a, b in zip(u[-20:], u[-19:]))  # decays monotonically


def test_bad_array_parameter_is_refused(spinner):
    """A start_pose with the wrong number of values is a clear error, not a silent default."""
    with pytest.raises(ValueError, match='start_pose needs 3'):
        SimNode(context=spinner.context,
                parameter_overrides=[Parameter('start_pose', value=[1.0, 2.0])])


def test_sim_node_moves_only_under_a_fresh_activation_from_dynamic_node(
        spinner, cmd_source, collector_factory):
    """sim_node (a real process) follows the chair-end rules of driver_node.

    Started under an ACTIVE gate it holds exactly zero (FAULT_NOT_ARMED); a fresh activation
    moves it; a foreign /cmd_vel publisher or a silent gate stops it (FAULT_NOT_ARMED) and the
    chair stays stopped when the gate beats again; a restarted sim_node does not resume under
    the old activation.
    """
    import os
    import subprocess
    import sys
    import time

    from diagnostic_msgs.msg import DiagnosticArray

    exe = os.path.join(os.path.dirname(sys.executable), 'sim_node')
    gate = cmd_source.gate
    gate.rearm = False
    cmd_source.command = (0.2, 0.3)
    states, diags = collector_factory(), collector_factory()
    cmd_source.create_subscription(ChairState, '/headchair/chair_state', states, 200)
    cmd_source.create_subscription(DiagnosticArray, '/diagnostics', diags, 50)
    not_armed = ChairState.FAULT_NOT_ARMED

    def since(t0):
        return [m for t, m in zip(states.times, states.msgs) if t >= t0]

    def still(seconds):
        t0 = time.monotonic()
        spinner.spin_for(seconds)
        got = since(t0)
        assert got and all(m.linear_velocity == 0.0 and m.fault_flags & not_armed for m in got)

    def moves():
        for _ in range(3):  # a loaded machine may starve an input past its timeout once
            gate.activate()
            if spinner.spin_until(lambda: states.last.linear_velocity > 0.05, 3.0):
                return
        pytest.fail('sim_node did not move after a fresh activation')

    def stops_within(t0, budget):
        assert spinner.spin_until(lambda: since(t0) and since(t0)[-1].fault_flags & not_armed,
                                  budget + 1.0)
        first = next(t for t, m in zip(states.times, states.msgs)
                     if t >= t0 and m.fault_flags & not_armed)
        assert first - t0 <= budget, first - t0

    for run in range(2):
        proc = subprocess.Popen([exe], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True)
        try:
            started = time.monotonic()
            assert spinner.spin_until(lambda: len(since(started)) > 10, 60.0)
            still(1.0)                  # gate ACTIVE since before this sim_node started
            if run == 1:
                break                   # restarted: did not resume under the old activation
            moves()
            t0 = time.monotonic()
            foreign = spinner.add(type(cmd_source)(name='teleop', context=spinner.context))
            foreign.command = (0.5, 0.0)
            stops_within(t0, 0.5)
            assert spinner.spin_until(lambda: any(
                kv.key == 'foreign /teleop' for m in diags.msgs for st in m.status
                for kv in st.values), 3.0)
            spinner.remove(foreign)
            spinner.spin_for(1.0)
            moves()
            gate.beating = False
            stops_within(gate.last_beat, 0.5)
            spinner.spin_for(0.5)
            gate.beating = True
            t1 = time.monotonic()
            spinner.spin_for(0.5)
            assert all(m.fault_flags & not_armed for m in since(t1))
        finally:
            proc.kill()
            proc.communicate(timeout=5)
