"""Output safety layer of DriveController: estop, NaN, stale odom/reference, limits, stops."""
import math

import numpy as np
import pytest

from headchair_control.core import AxisLimits, DriveController, DriveParams, DriveState

DT = 0.02


def run(ctl, t0, seconds, ref=(0.1, 0.4), odom=None, feed_ref=True, feed_odom=True):
    """Tick at 50 Hz; odometry follows the command (ideal chair) unless ``odom`` is given."""
    outs = []
    u = w = 0.0
    for i in range(int(round(seconds / DT))):
        t = t0 + i * DT
        if feed_ref:
            ctl.set_reference(t, *ref)
        if feed_odom:
            ctl.set_odometry(t, *(odom if odom is not None else (u, w)))
        o = ctl.tick(t)
        u, w = o.u_cmd, o.omega_cmd
        outs.append((t, o))
    return outs


def test_limits_never_exceeded_under_random_references():
    """Random references and odometry: |u|, |w| and their rates stay inside every limit."""
    p = DriveParams()
    ctl = DriveController(p)
    ctl.set_permission(True, 'gate ACTIVE')
    rng = np.random.default_rng(3)
    prev = (0.0, 0.0)
    for i in range(3000):
        t = i * DT
        if i % 7 == 0:
            ctl.set_reference(t, rng.uniform(-1, 1), rng.uniform(-5, 5))
        ctl.set_odometry(t, rng.uniform(-0.3, 0.3), rng.uniform(-1, 1))
        o = ctl.tick(t)
        assert 0.0 <= o.u_cmd <= p.linear.max_velocity + 1e-12
        assert abs(o.omega_cmd) <= p.angular.max_velocity + 1e-12
        for cur, last, lim in ((o.u_cmd, prev[0], p.linear), (o.omega_cmd, prev[1], p.angular)):
            rate = (abs(cur) - abs(last)) / DT
            assert rate <= lim.accel + 1e-9 and -rate <= lim.decel + 1e-9
        prev = (o.u_cmd, o.omega_cmd)


def test_estop_zero_at_once():
    """Estop: the very next command is exactly zero, whatever was commanded before."""
    ctl = DriveController(DriveParams())
    ctl.set_permission(True, 'gate ACTIVE')
    t = run(ctl, 0.0, 2.0)[-1][0]
    ctl.set_estop(True)
    o = ctl.tick(t + DT)
    assert (o.u_cmd, o.omega_cmd, o.state) == (0.0, 0.0, DriveState.ESTOP)


@pytest.mark.parametrize('bad', ['ref', 'odom'])
def test_nan_input_zero_at_once_with_clear_error(bad):
    """NaN in the reference or the odometry: zero at once; the reason names the input."""
    ctl = DriveController(DriveParams())
    ctl.set_permission(True, 'gate ACTIVE')
    t = run(ctl, 0.0, 2.0)[-1][0] + DT
    (ctl.set_reference if bad == 'ref' else ctl.set_odometry)(t, math.nan, 0.1)
    o = ctl.tick(t)
    assert (o.u_cmd, o.omega_cmd, o.state) == (0.0, 0.0, DriveState.INVALID_INPUT)
    assert ('reference' if bad == 'ref' else 'odometry') in o.reason and 'nan' in o.reason


def test_stale_odom_zero_at_once():
    """/odom silent for more than 0.5 s: zero at once (no closed loop without measurement)."""
    ctl = DriveController(DriveParams())
    ctl.set_permission(True, 'gate ACTIVE')
    outs = run(ctl, 0.0, 2.0)
    outs += run(ctl, 2.0, 0.6, feed_odom=False)
    late = [(t, o) for t, o in outs if t > 2.0 - DT + 0.5 + 1e-9]
    early = [(t, o) for t, o in outs if 2.0 <= t < 2.0 - DT + 0.5 - 1e-9]
    assert all(o.state is DriveState.TRACKING and o.u_cmd > 0 for _, o in early)
    assert late and all((o.u_cmd, o.omega_cmd) == (0.0, 0.0) and o.state is DriveState.NO_ODOM
                        for _, o in late)


def test_stale_reference_ramps_to_zero_at_the_decel_limit():
    """Reference silent: after 0.2 s the command ramps down at <= decel and reaches zero."""
    p = DriveParams()
    ctl = DriveController(p)
    ctl.set_permission(True, 'gate ACTIVE')
    u0 = run(ctl, 0.0, 2.0)[-1][1]
    outs = run(ctl, 2.0, 0.5, feed_ref=False, odom=(u0.u_cmd, u0.omega_cmd))
    stale = [o for t, o in outs if o.state is DriveState.NO_REFERENCE]
    assert stale and stale[-1].u_cmd == 0.0 and stale[-1].omega_cmd == 0.0
    assert 0.0 < stale[0].omega_cmd < u0.omega_cmd, 'a ramp, not a jump'


def test_zero_reference_is_a_stop_not_a_slow_compensated_approach():
    """Reference (0, 0) while moving: command reaches exactly zero within |cmd| / decel + 1 tick."""
    p = DriveParams()
    ctl = DriveController(p)
    ctl.set_permission(True, 'gate ACTIVE')
    last = run(ctl, 0.0, 2.0)[-1][1]
    outs = run(ctl, 2.0, 0.3, ref=(0.0, 0.0), odom=(last.u_cmd, last.omega_cmd))
    budget = max(last.u_cmd / p.linear.decel, last.omega_cmd / p.angular.decel) + DT
    zero_t = next(t for t, o in outs if (o.u_cmd, o.omega_cmd) == (0.0, 0.0))
    assert zero_t - 2.0 <= budget + 1e-9


def test_reverse_is_never_commanded():
    """A negative linear reference (or a braking compensation) never becomes a reverse command."""
    ctl = DriveController(DriveParams())
    ctl.set_permission(True, 'gate ACTIVE')
    assert all(o.u_cmd >= 0.0 for _, o in run(ctl, 0.0, 1.0, ref=(-0.1, 0.0), odom=(0.05, 0.0)))


def test_sign_change_brakes_then_accelerates():
    """Slewing from +0.5 to -0.5 rad/s: decelerate at decel through zero, then accelerate."""
    lim = AxisLimits(0.6, -0.6, 1.0, 5.0)
    x, xs = 0.5, []
    for _ in range(30):
        x = lim.slew(x, -0.5, DT)
        xs.append(x)
    assert xs[0] == pytest.approx(0.4) and xs[4] == pytest.approx(0.0, abs=1e-12)
    assert xs[5] == pytest.approx(-0.02) and xs[-1] == pytest.approx(-0.5)
