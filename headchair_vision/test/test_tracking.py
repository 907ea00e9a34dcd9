"""Step 3: per-eye constant-velocity Kalman filter (Q = I, R = 5 I), gating and prediction."""
from __future__ import annotations

import numpy as np
import pytest

from headchair_vision.core.tracking import EyeKalman, EyeStatus


def test_paper_covariances():
    """Q is the paper's I₂ mapped through G = [½I, I]ᵀ, R = 5 I₂."""
    k = EyeKalman()
    assert np.allclose(k.kf.R, 5 * np.eye(2))
    g = np.array([[0.5, 0], [0, 0.5], [1, 0], [0, 1]])
    assert np.allclose(k.kf.Q, g @ g.T)


def test_tracks_constant_velocity_and_smooths_noise():
    """A noisy ramp is tracked with lower error than the raw measurements."""
    rng = np.random.default_rng(0)
    k = EyeKalman()
    raw, filt = [], []
    for i in range(60):
        true = np.array([100 + 0.8 * i, 50.0])
        z = true + rng.normal(0, 1.0, 2)
        pos, st = k.step(z)
        assert st == EyeStatus.MEASURED
        if i > 15:
            raw.append(np.hypot(*(z - true)))
            filt.append(np.hypot(*(pos - true)))
    assert np.mean(filt) < 0.8 * np.mean(raw)


def test_outlier_is_gated_and_predicted():
    """A jump far outside the innovation covariance uses the prediction instead."""
    k = EyeKalman()
    for i in range(20):
        k.step(np.array([100.0 + i, 50.0]))
    expected = k.predict_position()
    assert k.mahalanobis2(np.array([140.0, 50.0])) > k.gate
    pos, st = k.step(np.array([140.0, 50.0]))
    assert st == EyeStatus.PREDICTED
    assert pos == pytest.approx(expected, abs=0.5)


def test_out_of_bounds_and_loss_then_lost():
    """Out-of-image measurements are ignored; after 5 predictions the eye is LOST (no position)."""
    k = EyeKalman(max_predicted=5)
    k.step(np.array([10.0, 10.0]), bounds=(320, 240))
    pos, st = k.step(np.array([-3.0, 10.0]), bounds=(320, 240))
    assert st == EyeStatus.PREDICTED and pos is not None
    for _ in range(4):
        assert k.step(None)[1] == EyeStatus.PREDICTED
    pos, st = k.step(None)
    assert st == EyeStatus.LOST and pos is None
    assert k.step(None) == (None, EyeStatus.LOST)


def test_default_bridges_one_missed_frame_only():
    """Default.

    One missed measurement is bridged by the prediction, the second loses the eye (the stop budget
    after the eyes are covered leaves room for one frame, docs/safety.md).
    """
    k = EyeKalman()
    for i in range(10):
        k.step(np.array([100.0 + i, 50.0]))
    assert k.step(None)[1] == EyeStatus.PREDICTED
    assert k.step(None) == (None, EyeStatus.LOST)


def test_reacquires_after_consistent_jump():
    """Three gated measurements in a row at a new place restart the track there (re-detection)."""
    k = EyeKalman(max_predicted=5, max_rejected=3)
    for _ in range(10):
        k.step(np.array([100.0, 50.0]))
    statuses = [k.step(np.array([160.0, 50.0]))[1] for _ in range(3)]
    assert statuses[:2] == [EyeStatus.PREDICTED] * 2 and statuses[2] == EyeStatus.MEASURED
    assert k.predict_position() == pytest.approx([160.0, 50.0])
    with pytest.raises(ValueError):
        EyeKalman(r=0)
