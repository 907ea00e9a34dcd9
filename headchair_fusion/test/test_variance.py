"""Both per-source variance recursions (paper section 2.3 and the innovation-based one)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from headchair_fusion.core import ConfigError, InnovationVariance, SecondMomentVariance

DEG = math.pi / 180.0


def test_paper_recursion_is_the_angles_second_moment():
    """sigma^2(k) = sigma^2(k-1) + 0.01 (beta^2 - sigma^2(k-1)) converges to E[beta^2]."""
    v = SecondMomentVariance(lam=0.01, initial=1e-4)
    v.update(0.1, 0.0, 0.0)
    assert v.variance == pytest.approx(1e-4 + 0.01 * (0.01 - 1e-4))
    for _ in range(2000):
        v.update(10 * DEG, 0.0, 0.0)
    assert v.variance == pytest.approx((10 * DEG) ** 2, rel=1e-3)


def test_paper_recursion_ignores_errors_innovation_recursion_sees_them():
    """A source off by 5 deg at beta=0: paper variance stays at its floor, innovation one grows."""
    paper, innov = SecondMomentVariance(), InnovationVariance(lam=0.05)
    for _ in range(100):
        paper.update(0.0, 5 * DEG, 1e-6)
        innov.update(0.0, 5 * DEG, 1e-6)
    assert paper.variance < 1e-4  # only decays from its initial value: the error is invisible
    assert innov.variance == pytest.approx((5 * DEG) ** 2, rel=0.02)


def test_innovation_recursion_estimates_measurement_noise():
    """Innovations of N(0, R + P) with P known give R back within 15 %."""
    rng = np.random.default_rng(0)
    r_true, p = (0.8 * DEG) ** 2, (0.3 * DEG) ** 2
    v = InnovationVariance(lam=0.02)
    est = []
    for _ in range(3000):
        est.append(v.update(0.0, rng.normal(0.0, math.sqrt(r_true + p)), p))
    assert np.mean(est[500:]) == pytest.approx(r_true, rel=0.15)


def test_floor_and_parameter_checks():
    """The variance never drops below its floor; bad lambda or floor is a ConfigError."""
    v = InnovationVariance(lam=1.0, initial=1e-4, floor=1e-5)
    v.update(0.0, 0.0, 1.0)
    assert v.variance == 1e-5
    with pytest.raises(ConfigError, match='lambda'):
        SecondMomentVariance(lam=0.0)
    with pytest.raises(ConfigError, match='floor'):
        InnovationVariance(floor=0.0)
