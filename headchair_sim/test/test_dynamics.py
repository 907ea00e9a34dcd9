"""Tests of the Eq. 28-29 chair model and its integrator."""
import math

import numpy as np
import pytest

from headchair_sim.core import PAPER_THETA, ChairParams, ChairPose, steady_state_velocity, step


def test_linear_step_matches_first_order_solution():
    """With omega = 0 Eq. 29 is first order: u(t) = u_ss (1 - exp(-th4 t / th1))."""
    p = ChairParams()
    pose = ChairPose()
    for _ in range(100):
        pose = step(pose, 0.1, 0.0, 0.01, p)
    t1, _, _, t4, _, _ = PAPER_THETA
    expected = 0.1 / t4 * (1.0 - math.exp(-t4 * 1.0 / t1))
    assert pose.u == pytest.approx(expected, rel=1e-6)
    assert pose.omega == 0.0
    # Straight ahead along +x: x is the integral of u.
    assert pose.y == pytest.approx(0.0, abs=1e-12)
    assert pose.x > 0.0


def test_positive_angular_command_turns_left():
    """REP 103: omega > 0 rotates counter-clockwise, the point of interest swings to +y."""
    p = ChairParams()
    pose = ChairPose()
    for _ in range(200):
        pose = step(pose, 0.1, 0.3, 0.01, p)
    assert pose.omega > 0.0 and pose.psi > 0.0 and pose.y > 0.0


def test_steady_state_matches_long_integration():
    """The fixed point of Eq. 29 is where the integrated model settles."""
    p = ChairParams()
    pose = ChairPose()
    for _ in range(2000):
        pose = step(pose, 0.12, 0.2, 0.01, p)
    u_ss, w_ss = steady_state_velocity(0.12, 0.2)
    assert pose.u == pytest.approx(u_ss, rel=1e-4)
    assert pose.omega == pytest.approx(w_ss, rel=1e-4)


def test_substepping_is_independent_of_call_rate():
    """One 0.5 s call and fifty 10 ms calls give the same state (internal steps <= 5 ms)."""
    p = ChairParams()
    a = step(ChairPose(), 0.1, 0.4, 0.5, p)
    b = ChairPose()
    for _ in range(50):
        b = step(b, 0.1, 0.4, 0.01, p)
    np.testing.assert_allclose(a.as_array(), b.as_array(), atol=1e-9)


@pytest.mark.parametrize('bad', [float('nan'), float('inf')])
def test_non_finite_command_is_rejected(bad):
    """A NaN command must never be integrated into the state."""
    with pytest.raises(ValueError, match='finite'):
        step(ChairPose(), bad, 0.0, 0.01, ChairParams())


def test_params_validation():
    """Non-physical inertias are refused."""
    with pytest.raises(ValueError, match='theta_1'):
        ChairParams(theta=(0.0, 0.1, 0, 1, 0, 1))
    scaled = ChairParams().scaled((1.3,) * 6)
    assert scaled.theta[0] == pytest.approx(0.4087 * 1.3)
