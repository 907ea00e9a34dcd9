"""Neutral calibration: averages a still head, refuses motion, face loss and silence."""
import math

import numpy as np
import pytest

from headchair_control.core import NeutralCalibrator


def feed(cal, alphas, betas, rate=30.0, valid=None):
    res = None
    for i, (a, b) in enumerate(zip(alphas, betas)):
        res = cal.add(i / rate, a, b, True if valid is None else valid[i])
        if res is not None:
            return res
    return res


def test_still_head_gives_the_mean():
    """1 s of a still head (0.5 deg noise) gives its mean within 0.1 deg."""
    rng = np.random.default_rng(1)
    cal = NeutralCalibrator(duration=1.0)
    cal.start(0.0)
    a = 0.05 + rng.normal(0, math.radians(0.5), 40)
    b = -0.1 + rng.normal(0, math.radians(0.5), 40)
    res = feed(cal, a, b)
    assert res is not None and res.success
    assert res.neutral.alpha == pytest.approx(np.mean(a[:31]), abs=math.radians(0.1))
    assert res.neutral.beta == pytest.approx(-0.1, abs=math.radians(0.3))
    assert not cal.active


def test_moving_head_is_refused_with_reason():
    """A head turning 10 deg during the window is refused and names the spread."""
    cal = NeutralCalibrator()
    cal.start(0.0)
    res = feed(cal, [0.0] * 40, np.linspace(0, math.radians(10), 40))
    assert res is not None and not res.success and 'head moved' in res.reason


def test_face_lost_is_refused():
    """Invalid poses for longer than max_gap refuse; a single one is skipped, never averaged."""
    cal = NeutralCalibrator(max_gap=0.2)
    cal.start(0.0)
    res = feed(cal, [0.0] * 20, [0.0] * 20, valid=[True] * 5 + [False] * 15)
    assert res is not None and not res.success and 'face lost' in res.reason
    cal.start(0.0)
    res = feed(cal, [0.01] * 40, [0.0] * 20 + [9.0] + [0.0] * 19,
               valid=[True] * 20 + [False] + [True] * 19)
    assert res is not None and res.success and res.neutral.beta == 0.0


def test_no_poses_is_refused_by_tick():
    """No pose for longer than max_gap refuses from the clock alone."""
    cal = NeutralCalibrator(max_gap=0.2)
    cal.start(0.0)
    assert cal.tick(0.1) is None
    res = cal.tick(0.25)
    assert res is not None and not res.success and 'no valid head pose' in res.reason
