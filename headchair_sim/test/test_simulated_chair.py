"""SimulatedChair options: theta mismatch, disturbances, noise, start pose, command timeout."""
import math

import numpy as np
import pytest

from headchair_sim.core import PAPER_THETA, ChairParams, steady_state_velocity
from headchair_sim.core.simulated_chair import SimulatedChair


def _run(chair: SimulatedChair, cmd, seconds: float, dt: float = 0.02):
    t, out = 0.0, []
    chair.advance(t)
    while t < seconds - 1e-9:
        chair.set_command(*cmd, t)
        t += dt
        out.append(chair.advance(t))
    return out


def test_constant_disturbance_shifts_the_steady_state_as_eq_29_says():
    """delta_u = 0.1 m/s^2 adds theta_1 * delta_u / theta_4 to the settled u."""
    base = _run(SimulatedChair(), (0.5, 0.0), 6.0)[-1]
    pushed = _run(SimulatedChair(delta=(0.0, 0.0, 0.1, 0.0)), (0.5, 0.0), 6.0)[-1]
    t1, t4 = PAPER_THETA[0], PAPER_THETA[3]
    assert pushed.u - base.u == pytest.approx(t1 * 0.1 / t4, rel=1e-3)


def test_drift_disturbance_moves_the_pose_sideways():
    """delta_y = 0.05 m/s moves a chair at rest 0.1 m in 2 s."""
    s = _run(SimulatedChair(delta=(0.0, 0.05, 0.0, 0.0)), (0.0, 0.0), 2.0)[-1]
    assert (s.x, s.y) == pytest.approx((0.0, 0.1), abs=1e-9)


def test_theta_mismatch_changes_the_response_not_the_command_path():
    """Doubling theta_1 (mass) halves the early acceleration; steady state is unchanged."""
    nominal = _run(SimulatedChair(), (0.5, 0.0), 5.0)
    heavy = _run(SimulatedChair(ChairParams().scaled((2, 1, 1, 1, 1, 1))), (0.5, 0.0), 5.0)
    assert heavy[0].u == pytest.approx(nominal[0].u / 2, rel=0.05)
    assert heavy[-1].u == pytest.approx(steady_state_velocity(0.5, 0.0)[0], abs=2e-3)


def test_velocity_noise_is_seeded_and_has_the_configured_std():
    runs = [_run(SimulatedChair(velocity_noise=(0.02, 0.01), seed=7), (0.0, 0.0), 8.0)
            for _ in range(2)]
    w = np.array([s.omega for s in runs[0]])
    assert w.tolist() == [s.omega for s in runs[1]]
    assert 0.008 < w.std() < 0.012


def test_start_pose_and_timeout():
    """Start pose is the base_link pose; a command older than cmd_timeout is zero."""
    chair = SimulatedChair(start=(1.0, -2.0, math.pi / 2), cmd_timeout=0.3)
    s = chair.advance(0.0)
    assert (s.x, s.y, s.yaw) == pytest.approx((1.0, -2.0, math.pi / 2))
    chair.set_command(0.5, 0.0, 0.0)
    assert chair.command_at(0.29) == (0.5, 0.0) and chair.command_at(0.31) == (0.0, 0.0)
    assert not chair.set_command(math.nan, 0.0, 0.4)
    with pytest.raises(ValueError, match='delta'):
        SimulatedChair(delta=(0.0, math.inf, 0.0, 0.0))
