"""Eq. 30-31 kinematic law: REP 103 signs, tanh bound, cos slow-down, alpha gate, dead zone."""
import math

import pytest

from headchair_control.core import (AlphaGate, CameraMount, ControlError, KinematicParams,
                                    dead_zone, orientation_error, velocity_reference)

P = KinematicParams(beta_dead_zone=0.0)


def test_head_left_turns_left_and_right_turns_right():
    """beta > 0 (user's own left) gives omega > 0 (REP 103 counter-clockwise), and vice versa."""
    assert velocity_reference(0.3, False, P)[1] == pytest.approx(4.0 * math.tanh(0.3))
    assert velocity_reference(-0.3, False, P)[1] == pytest.approx(-4.0 * math.tanh(0.3))


def test_omega_bounded_by_k_and_u_slows_when_turning():
    """|omega_ref| < k for any error; u_ref = V cos(psi_tilde) when forward, 0 when not."""
    assert abs(velocity_reference(10.0, True, P)[1]) < 4.0
    assert velocity_reference(0.0, True, P)[0] == pytest.approx(0.1)
    assert velocity_reference(0.5, True, P)[0] == pytest.approx(0.1 * math.cos(0.5))
    assert velocity_reference(0.5, False, P)[0] == 0.0


def test_never_reverses_beyond_90_degrees():
    """The paper's V cos(psi_tilde) drives backwards for |psi_tilde| > 90 deg; clamped at 0."""
    assert velocity_reference(2.5, True, P)[0] == 0.0


def test_dead_zone_is_continuous():
    """Zero inside the dead zone, and no jump at its edge (shifted, not cut)."""
    w = math.radians(4.0)
    assert dead_zone(0.9 * w, w) == 0.0 and dead_zone(-0.9 * w, w) == 0.0
    assert dead_zone(w + 1e-6, w) == pytest.approx(1e-6)
    assert dead_zone(-(w + 0.1), w) == pytest.approx(-0.1)
    p = KinematicParams(beta_dead_zone=w)
    edge = [velocity_reference(w + d, False, p)[1] for d in (-1e-4, 1e-4)]
    assert abs(edge[1] - edge[0]) < 1e-3


def test_alpha_gate_hysteresis():
    """Go above +5 deg, stop below +2 deg; noise between the two never toggles."""
    g = AlphaGate(math.radians(5), math.radians(2))
    seq = [3, 4.9, 6, 3, 2.5, 4, 1.9, 4.9]
    out = [g.update(math.radians(a)) for a in seq]
    assert out == [False, False, True, True, True, True, False, False]


def test_camera_mount_world_uses_heading_error():
    """world: psi_tilde = wrap(beta - psi); chair: psi_tilde = beta."""
    assert orientation_error(0.3, 0.1, CameraMount.WORLD) == pytest.approx(0.2)
    assert orientation_error(3.0, -3.0, CameraMount.WORLD) == pytest.approx(6.0 - 2 * math.pi)
    assert orientation_error(0.3, 0.1, CameraMount.CHAIR) == pytest.approx(0.3)
    with pytest.raises(ControlError, match='needs the chair heading'):
        orientation_error(0.3, None, CameraMount.WORLD)


def test_bad_parameters_are_refused():
    """alpha_stop >= alpha_go would let noise toggle motion: refused at construction."""
    with pytest.raises(ControlError, match='alpha_stop'):
        KinematicParams(alpha_go=0.02, alpha_stop=0.05)
    with pytest.raises(ControlError, match='k must be'):
        KinematicParams(k=math.nan)
