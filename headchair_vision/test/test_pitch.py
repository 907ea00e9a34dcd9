"""Absolute pitch from the eye midpoint against the calibrated neutral pose."""
from __future__ import annotations

import math

import numpy as np
import pytest

from headchair_vision.core.flow_synth import face_patch_points, project_head
from headchair_vision.core.pitch import AbsolutePitch

F = 300.0
DEG = math.pi / 180.0


def _eyes(alpha, beta, mid_y_mm=-30.0):
    head = face_patch_points(1, eye_midpoint_mm=(0.0, mid_y_mm, 600.0))
    eyes = head._replace(points_mm=np.array([[-31.5, 0.0, 0.0], [31.5, 0.0, 0.0]]))
    return project_head(eyes, alpha, beta, 0.0, F)


@pytest.mark.parametrize('alpha_deg', [-15, -10, -5, 0, 5, 10, 15])
@pytest.mark.parametrize('beta_deg', [0, 15])
def test_pitch_from_eye_midpoint(alpha_deg, beta_deg):
    """Known pitch (deg) comes back within 0.5 deg, also with the head turned; > 0 is forward."""
    est = AbsolutePitch(pivot_back_mm=100.0, ipd_mm=63.0)
    neutral = _eyes(0.0, 0.0)
    est.calibrate(neutral[:, 1].mean(), float(np.linalg.norm(neutral[1] - neutral[0])), F)
    assert est.neutral.depth_mm == pytest.approx(600.0, rel=0.01)
    eyes = _eyes(alpha_deg * DEG, beta_deg * DEG)
    got = math.degrees(est.estimate(eyes[:, 1].mean(), F))
    assert got == pytest.approx(alpha_deg, abs=0.5)


def test_uncalibrated_or_nan_gives_nan():
    """No neutral pose or no eyes: NaN, never a made-up zero."""
    est = AbsolutePitch()
    assert math.isnan(est.estimate(10.0, F))
    est.calibrate(0.0, 31.5, F)
    assert math.isnan(est.estimate(float('nan'), F))
    assert est.variance(0.3, F) == pytest.approx((0.3 * 600 / 300 / 100) ** 2, rel=0.01)


def test_rejects_bad_geometry():
    """A non-positive pivot distance or IPD is a ValueError at construction."""
    with pytest.raises(ValueError, match='pivot_back_mm'):
        AbsolutePitch(pivot_back_mm=0.0)
