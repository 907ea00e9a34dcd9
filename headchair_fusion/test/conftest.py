"""Fusion test fixtures: simulated beta_p / beta_f streams of a known head, with failures."""
from __future__ import annotations

import math

import numpy as np
import pytest

DEG = math.pi / 180.0
FPS = 30.0


def simulate(failure: str, n: int = 300, seed: int = 0, fail=(120, 150)):
    """Truth (20 deg, 0.2 Hz sine), beta_p (0.5 deg noise) and an anchored beta_f per frame.

    failure: 'none', 'eyes_lost' (beta_p absent), 'lighting' (beta_p 8 deg noise) or
    'frozen' (beta_p stuck at its last good value, bit-identical) over frames ``fail``.
    Returns (t, truth, beta_p with NaN = absent, beta_f).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FPS
    truth = 20 * DEG * np.sin(2 * math.pi * 0.2 * t)
    bp = truth + rng.normal(0.0, 0.5 * DEG, n)
    bf = np.zeros(n)
    acc = 0.0
    for k in range(n):
        acc += (truth[k] - truth[k - 1] if k else 0.0) + rng.normal(0.0, 0.03 * DEG)
        bad = fail[0] <= k < fail[1]
        if bad and failure == 'eyes_lost':
            bp[k] = math.nan
        elif bad and failure == 'lighting':
            bp[k] = truth[k] + rng.normal(0.0, 8 * DEG)
        elif bad and failure == 'frozen':
            bp[k] = bp[fail[0] - 1]
        elif abs(bp[k] - acc) < 6 * DEG:
            acc += 0.05 * (bp[k] - acc)  # the vision side's re-anchoring to a trusted beta_p
        bf[k] = acc
    return t, truth, bp, bf


@pytest.fixture
def sim():
    """The simulated source streams (see ``simulate``)."""
    return simulate
