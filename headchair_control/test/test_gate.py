"""Safety gate: no motion before calibration and enable, watchdog deadline, no lurch, estop."""
import math

import pytest

from headchair_control.core import (CameraMount, GateParams, GateState, KinematicParams, Neutral,
                                    SafetyGate)

D = math.radians
RATE = 30.0


def make(enable=True, mount=CameraMount.CHAIR):
    g = SafetyGate(KinematicParams(camera_mount=mount), GateParams())
    g.set_neutral(Neutral(0.02, -0.01, 0.0 if mount is CameraMount.WORLD else None))
    if enable:
        assert g.enable(True)[0]
    return g


def drive(g, t0, seconds, alpha, beta, valid=True):
    """Feed poses at 30 Hz (angles relative to neutral) and return (t, output) pairs."""
    out = []
    n = int(round(seconds * RATE))
    for i in range(n):
        t = t0 + i / RATE
        g.on_head(t, 0.02 + alpha, -0.01 + beta, valid)
        out.append((t, g.output(t)))
    return out


def test_no_motion_before_calibration_and_enable():
    """Uncalibrated: enable refused and zero output; calibrated but not enabled: zero output."""
    g = SafetyGate(KinematicParams(), GateParams())
    ok, why = g.enable(True)
    assert not ok and 'calibrate' in why
    g.on_head(0.0, D(20), D(20), True)
    assert (g.output(0.0).u_ref, g.output(0.0).omega_ref) == (0.0, 0.0)
    assert g.output(0.0).state is GateState.UNCALIBRATED
    g.set_neutral(Neutral(0.0, 0.0))
    for t, o in drive(g, 0.0, 0.5, D(20), D(20)):
        assert (o.u_ref, o.omega_ref, o.state) == (0.0, 0.0, GateState.DISABLED)


def test_forward_and_turn_after_neutral():
    """Enabled: neutral first (ACTIVE), then tilt forward 10 deg and turn left 15 deg."""
    g = make()
    assert drive(g, 0.0, 0.1, 0.0, 0.0)[-1][1].state is GateState.ACTIVE
    o = drive(g, 0.1, 0.2, D(10), D(15))[-1][1]
    e = D(15) - D(4)
    assert o.u_ref == pytest.approx(0.1 * math.cos(e))
    assert o.omega_ref == pytest.approx(4.0 * math.tanh(e))
    o = drive(g, 0.3, 0.2, D(-5), D(-15))[-1][1]
    assert o.u_ref == 0.0 and o.omega_ref < 0.0


def test_enable_with_head_turned_waits_for_neutral():
    """Enabled while the head is turned and forward: no motion until it passes near neutral."""
    g = make()
    for _, o in drive(g, 0.0, 1.0, D(10), D(20)):
        assert (o.u_ref, o.omega_ref) == (0.0, 0.0) and o.state is GateState.WAIT_NEUTRAL
    assert drive(g, 1.0, 0.1, D(1), D(2))[-1][1].state is GateState.ACTIVE


def test_timeout_reaches_zero_within_deadline():
    """No pose after the last valid one: full until 0.14 s, exactly zero from 0.2 s."""
    g = make()
    drive(g, 0.0, 0.1, 0.0, 0.0)
    t_last = drive(g, 0.1, 0.5, D(10), D(15))[-1][0]
    full = g.output(t_last).omega_ref
    assert g.output(t_last + 0.139).omega_ref == pytest.approx(full)
    assert 0.0 < g.output(t_last + 0.17).omega_ref < full
    o = g.output(t_last + 0.2)
    assert (o.u_ref, o.omega_ref) == (0.0, 0.0) and o.state is GateState.WAIT_NEUTRAL
    assert 'no valid head pose' in o.reason


def test_deadline_counts_from_the_camera_stamp_and_old_poses_are_refused():
    """A pose taken 0.05 s before it arrives leaves 0.15 s, not 0.2 s, of following.

    One taken 0.2 s before (a backlog) is refused and does not extend the deadline or steer.
    """
    g = make()
    drive(g, 0.0, 0.1, 0.0, 0.0)
    t = drive(g, 0.1, 0.5, D(10), D(15))[-1][0] + 1 / RATE
    assert g.on_head(t, 0.02 + D(10), -0.01 + D(15), True, stamp=t - 0.05)
    assert g.output(t + 0.15).omega_ref == 0.0
    g = make()
    drive(g, 0.0, 0.1, 0.0, 0.0)
    t = drive(g, 0.1, 0.5, D(10), D(15))[-1][0]
    assert not g.on_head(t + 0.1, 0.02 + D(10), -0.01 + D(-15), True, stamp=t - 0.1)
    assert g.stale_poses == 1
    o = g.output(t + 0.17)
    assert 0.0 < o.omega_ref < 4.0  # still fading the last fresh (left) command, never right
    assert g.output(t + 0.2).omega_ref == 0.0


def test_freeze_past_the_deadline_needs_neutral_again():
    """The gate stalls 2 s (its process frozen) while following.

    The first fresh pose after it, head still turned, does not resume; the head back near neutral
    does, as a new activation.
    """
    g = make()
    drive(g, 0.0, 0.1, 0.0, 0.0)
    o = drive(g, 0.1, 0.5, D(10), D(15))[-1][1]
    assert o.state is GateState.ACTIVE and o.activation == 1 and o.active_since == 0.0
    t = 2.6
    g.on_head(t, 0.02 + D(10), -0.01 + D(15), True)
    o = g.output(t)
    assert (o.u_ref, o.omega_ref, o.state) == (0.0, 0.0, GateState.WAIT_NEUTRAL)
    assert o.active_since is None
    o = drive(g, t, 0.1, 0.0, 0.0)[-1][1]
    assert o.state is GateState.ACTIVE and o.activation == 2 and o.active_since == t


def test_chair_end_fault_while_following_needs_neutral_again():
    """The chair end reports 'not armed' right after activation (grace.

    It is arming) and then for > 0.3 s: the gate leaves ACTIVE, naming the fault; the head back at
    neutral re-arms.
    """
    g = make()
    g.on_stage_holding(0.0, 'chair', 'FAULT_NOT_ARMED')
    drive(g, 0.0, 0.1, 0.0, 0.0)
    g.on_stage_holding(0.05, 'chair', None)
    assert drive(g, 0.1, 0.5, D(10), D(15))[-1][1].state is GateState.ACTIVE
    g.on_stage_holding(0.6, 'chair', 'FAULT_CMD_TIMEOUT')
    assert drive(g, 0.6, 0.3, D(10), D(15))[-1][1].state is GateState.ACTIVE
    o = drive(g, 0.9, 0.1, D(10), D(15))[-1][1]
    assert (o.u_ref, o.omega_ref, o.state) == (0.0, 0.0, GateState.WAIT_NEUTRAL)
    assert 'FAULT_CMD_TIMEOUT' in o.reason
    g.on_stage_holding(1.0, 'chair', None)
    for _, o in drive(g, 1.0, 0.5, D(10), D(15)):
        assert o.state is GateState.WAIT_NEUTRAL
    assert drive(g, 1.5, 0.1, 0.0, 0.0)[-1][1].state is GateState.ACTIVE


def test_invalid_pose_fades_at_once_and_resume_needs_neutral():
    """Invalid pose: fade starts at once, zero within loss_ramp; a turned head does not resume."""
    g = make()
    drive(g, 0.0, 0.1, 0.0, 0.0)
    t = drive(g, 0.1, 0.5, D(10), D(15))[-1][0]
    g.on_head(t + 0.03, math.nan, math.nan, False)
    o = g.output(t + 0.05)
    assert o.state is GateState.STOPPING and 0.0 < o.omega_ref < 4.0 * math.tanh(D(11))
    assert g.output(t + 0.03 + 0.06).omega_ref == 0.0
    for _, o in drive(g, t + 0.2, 1.0, D(10), D(15)):  # face back, still turned: no lurch
        assert (o.u_ref, o.omega_ref) == (0.0, 0.0)
    assert drive(g, t + 1.2, 0.1, 0.0, 0.0)[-1][1].state is GateState.ACTIVE
    o = drive(g, t + 1.3, 0.1, D(3), 0.0)[-1][1]
    assert o.u_ref == 0.0, 'the alpha gate restarts closed: 3 deg is below go (5 deg)'


def test_estop_zero_at_once_and_stays_disabled():
    """Estop: zero immediately; released: still disabled until enable is called again."""
    g = make()
    drive(g, 0.0, 0.1, 0.0, 0.0)
    t = drive(g, 0.1, 0.3, D(10), D(15))[-1][0]
    g.set_estop(True)
    o = g.output(t)
    assert (o.u_ref, o.omega_ref, o.state) == (0.0, 0.0, GateState.ESTOP)
    assert not g.enable(True)[0]
    g.set_estop(False)
    for _, o in drive(g, t, 0.3, 0.0, 0.0):
        assert o.state is GateState.DISABLED and o.u_ref == 0.0
    assert 'estop' in o.reason.lower() or 'emergency' in o.reason
    assert g.enable(True)[0]
    assert drive(g, t + 0.3, 0.1, 0.0, 0.0)[-1][1].state is GateState.ACTIVE


def test_world_mount_turns_toward_the_head_heading():
    """world: the chair turns until psi reaches beta; stale /odom heading stops it."""
    g = make(mount=CameraMount.WORLD)
    g.on_heading(0.0, 0.0)
    drive(g, 0.0, 0.1, 0.0, 0.0)
    g.on_heading(0.1, D(30))
    o = drive(g, 0.1, 0.1, 0.0, D(30))[-1][1]
    assert o.omega_ref == 0.0, 'heading already matches the head: no turn'
    g.on_heading(0.2, D(10))
    o = drive(g, 0.2, 0.1, 0.0, D(30))[-1][1]
    assert o.omega_ref == pytest.approx(4.0 * math.tanh(D(16)))
    o = drive(g, 0.3, 0.7, 0.0, D(30))[-1][1]  # no heading update for 0.7 s
    assert o.omega_ref == 0.0 and 'odom' in o.reason


def test_world_mount_resume_needs_the_head_pointing_where_the_chair_points():
    """World mount: after a loss, neutral means pointing where the chair points now.

    A head back at the calibration direction is not 'neutral' when the chair has turned 40 deg
    meanwhile (it would swing the chair back); pointing ahead is.
    """
    g = make(mount=CameraMount.WORLD)
    g.on_heading(0.0, 0.0)
    drive(g, 0.0, 0.1, 0.0, 0.0)
    g.on_head(0.1, math.nan, math.nan, False)
    assert g.output(0.3).state is GateState.WAIT_NEUTRAL
    g.on_heading(0.3, D(40))
    o = drive(g, 0.3, 0.3, 0.0, 0.0)[-1][1]
    assert o.state is GateState.WAIT_NEUTRAL and o.omega_ref == 0.0
    assert drive(g, 0.6, 0.1, 0.0, D(40))[-1][1].state is GateState.ACTIVE
