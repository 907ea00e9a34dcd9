"""Eq. 32-34 on the Eq. 29 chair model (headchair_sim, test-only): exact inverse, robust tracking.

Numbers asserted here are the ones docs/control.md reports (bench/control_step_response.py).
"""
import numpy as np
import pytest

from headchair_control.core import (PAPER_GAINS, PAPER_THETA, CompensationParams, DriveParams,
                                    FilteredDerivative, compensate, sigma, simulate_step,
                                    step_metrics)

from headchair_sim import core as sim  # the Eq. 29 chair as the plant (test dependency)


def plant(u, w, u_cmd, w_cmd, dt, params=sim.ChairParams()):
    s = sim.step(sim.ChairPose(u=u, omega=w), u_cmd, w_cmd, dt, params)
    return s.u, s.omega


def test_closed_loop_obeys_sigma_exactly():
    """Same theta: the chair's acceleration (Eq. 29) under the command equals (sigma_1, sigma_2)."""
    rng = np.random.default_rng(7)
    for u, w, ur, wr, urd, wrd in rng.uniform([-0.3, -1, 0, -1, -1, -2], [0.3, 1, 0.3, 1, 1, 2],
                                              (200, 6)):
        s1, s2 = sigma(ur, urd, u, 0.9), sigma(wr, wrd, w, 0.2)
        ud, wd = sim.dynamics_rate(u, w, *compensate(u, w, s1, s2, PAPER_THETA), PAPER_THETA)
        assert ud == pytest.approx(s1, abs=1e-12) and wd == pytest.approx(s2, abs=1e-12)


def test_filtered_derivative_of_a_ramp_and_a_step():
    """A 0.5/s ramp reads 0.5/s after settling; a step's pulse keeps its area (unit DC gain)."""
    d = FilteredDerivative(0.05)
    vals = [d.update(0.5 * k * 0.02, 0.02) for k in range(50)]
    assert vals[-1] == pytest.approx(0.5, rel=1e-6)
    d = FilteredDerivative(0.05)
    d.update(0.0, 0.02)
    area = sum(d.update(1.0, 0.02) * 0.02 for _ in range(100))
    assert area == pytest.approx(1.0, rel=1e-3)


def metrics(params, u_ref=0.1, w_ref=0.4, seconds=6.0):
    tu = simulate_step(params, plant, u_ref, 0.0, seconds)
    tw = simulate_step(params, plant, 0.0, w_ref, seconds)
    return step_metrics(tu.t, tu.u, u_ref), step_metrics(tw.t, tw.omega, w_ref), tu, tw


def test_nominal_step_tracks_without_error_or_overshoot():
    """Same theta: zero steady-state error, no overshoot, 10-90 % rise 0.48 s (u) / 0.32 s (w)."""
    mu, mw, _, _ = metrics(DriveParams())
    assert abs(mu.steady_state_error) < 0.5 and abs(mw.steady_state_error) < 0.5
    assert mu.overshoot < 1.0 and mw.overshoot < 1.0
    assert mu.rise_time == pytest.approx(0.48, abs=0.05)
    assert mw.rise_time == pytest.approx(0.32, abs=0.05)


def test_without_compensation_the_chair_misses_omega_by_14_percent():
    """Raw reference to the chair: omega settles at w_ref/theta_6 (+14 %), u at u_ref/theta_4."""
    mu, mw, _, _ = metrics(DriveParams(compensate=False))
    assert mw.steady_state_error == pytest.approx(100 * (1 - 1 / PAPER_THETA[5]), abs=0.5)
    assert mu.steady_state_error == pytest.approx(100 * (1 - 1 / PAPER_THETA[3]), abs=0.2)


@pytest.mark.parametrize('scale', [0.7, 1.3])
@pytest.mark.parametrize('which', ['all', 'theta_4', 'theta_6', 'theta_1_2'])
def test_tracks_with_theta_off_by_30_percent(scale, which):
    """Controller theta 30 % off (plant = paper): stable, inside the limits, |ss error| <= 22 %."""
    idx = {'all': range(6), 'theta_4': [3], 'theta_6': [5], 'theta_1_2': [0, 1]}[which]
    theta = tuple(t * scale if i in idx else t for i, t in enumerate(PAPER_THETA))
    p = DriveParams(compensation=CompensationParams(theta=theta))
    mu, mw, tu, tw = metrics(p)
    assert abs(mu.steady_state_error) <= 22.0 and abs(mw.steady_state_error) <= 22.0
    assert np.all(np.abs(tu.u_cmd) < p.linear.max_velocity)  # not held up by the limits
    assert np.all(np.abs(tw.omega_cmd) < p.angular.max_velocity)
    tail = tw.omega[-50:]
    assert np.ptp(tail) < 1e-3, 'settled, not oscillating or drifting'


def test_paper_gains_go_unstable_when_theta_6_is_overestimated():
    """k_omega = 0.2 (paper): theta_6 estimated 30 % high runs omega into the 0.6 rad/s limit."""
    theta = tuple(t * 1.3 if i == 5 else t for i, t in enumerate(PAPER_THETA))
    p = DriveParams(compensation=CompensationParams(theta, *PAPER_GAINS))
    _, mw, _, tw = metrics(p, w_ref=0.2)
    assert tw.omega_cmd[-1] == pytest.approx(p.angular.max_velocity)
    assert mw.steady_state_error < -100.0
