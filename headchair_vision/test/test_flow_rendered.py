"""Flow pose + fusion on rendered ground truth (320x240): accuracy, eye loss, pitch sign, drift."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from headchair_vision.core import RenderConfig
from headchair_vision.core.flow_eval import dim_light, hide_eyes, run_rendered
from headchair_vision.core.flow_pose import AxisAnchor
from headchair_vision.core.flow_processor import FlowProcessorConfig
from headchair_vision.core.sequences import Keyframe, driving_script, sample, static_test, sweep

CFG = RenderConfig()
T0, T1 = 1.6, 2.6      # the second with the eyes hidden / unusable, during a 10 -> -10 deg turn
TURN = [Keyframe(0, 0, 1.0, ramp_s=0), Keyframe(10, 0, 0.5), Keyframe(-10, 0, 1.5, ramp_s=1.0),
        Keyframe(0, 0, 1.0)]


def _deg_err(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.degrees(np.abs(est - truth))


@pytest.fixture(scope='module')
def static_run():
    # A camera's sensor noise (camera_node's render_noise): on a noise-free render of a still
    # head β_p converges to bit-identical values, and fusion rightly takes that for a frozen
    # source (its frozen_frames check) and leaves the holds invalid.
    return run_rendered(dataclasses.replace(CFG, noise_sigma=2.0), sample(static_test(hold_s=1.0)))


def test_fused_beta_meets_target_on_the_static_test(static_run):
    """Paper's static test 0 -> +-5..+-20 deg: fused beta MAE <= 1.0 deg, max <= 2.0 deg."""
    r = static_run
    calibrated = np.flatnonzero(np.isfinite(r.fused_beta))[0]
    assert calibrated <= 20  # the neutral pose is calibrated within the first 0.7 s
    m = r.face_visible & (np.arange(len(r.t)) >= calibrated)
    err = _deg_err(r.fused_beta, r.truth_beta)[m]
    assert np.all(np.isfinite(err))
    assert err.mean() <= 1.0 and err.max() <= 2.0


def test_fusion_is_no_worse_than_beta_p(static_run):
    """Fusing beta_f does not cost accuracy against beta_p alone (within 0.1 deg MAE)."""
    r = static_run
    bp = r.column('homography', 'beta')
    m = np.isfinite(bp) & np.isfinite(r.fused_beta)
    assert _deg_err(r.fused_beta, r.truth_beta)[m].mean() <= \
        _deg_err(bp, r.truth_beta)[m].mean() + 0.1


def test_one_second_of_unusable_eyes_keeps_fused_beta_within_3_deg():
    """Light down to 5 % for 1 s during a 20 deg turn: fused beta valid and within 3 deg then."""
    r = run_rendered(CFG, sample(TURN), dim_light(T0, T1, 0.05))
    m = (r.t >= T0) & (r.t < T1)
    err = _deg_err(r.fused_beta, r.truth_beta)[m]
    assert np.all(np.isfinite(err))  # valid throughout: beta_f carried it
    assert err.max() <= 3.0


def test_one_second_with_the_eyes_hidden_is_invalid_then_right_again():
    """Eyes hidden for 1 s during a 20 deg turn: fused beta invalid, never wrong.

    Fusion bridges at most one frame without beta_p (the stop budget: flow alone is not trusted
    to steer), so the gate stops the chair; once the eyes are back the fused beta is valid
    within 0.2 s and within 3 deg of the truth.
    """
    r = run_rendered(CFG, sample(TURN), hide_eyes(CFG, T0, T1))
    hidden = (r.t >= T0) & (r.t < T1)
    valid = np.isfinite(r.fused_beta)
    assert not valid[hidden][1:].any(), 'a fused beta without the eyes for more than one frame'
    err = _deg_err(r.fused_beta, r.truth_beta)
    assert np.all(err[valid & hidden] <= 3.0)
    back = r.t >= T1
    first = np.flatnonzero(valid & back)[0]
    assert r.t[first] - T1 <= 0.2
    assert err[valid & back].max() <= 3.0


def test_pitch_sign_on_the_driving_script():
    """Driving script: alpha sign right on >= 99 % of face-visible frames with |alpha| >= 5 deg.

    No flips; while the face is out of frame, alpha is invalid after at most 0.2 s.
    """
    r = run_rendered(CFG, sample(driving_script()))
    gone = np.flatnonzero(~r.face_visible)
    assert np.all(np.isnan(r.fused_alpha[gone[7:]]))
    big = (np.abs(np.degrees(r.truth_alpha)) >= 5.0) & r.face_visible
    est = r.fused_alpha[big]
    agree = np.sign(np.nan_to_num(est)) == np.sign(r.truth_alpha[big])
    assert agree.mean() >= 0.99
    # no sign flip inside any run of consecutive frames with |alpha| >= 5 deg
    idx = np.flatnonzero(big)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    for run in runs:
        s = np.sign(r.fused_alpha[run])
        s = s[np.isfinite(s)]
        assert np.all(s == s[0])
    m = r.face_visible & np.isfinite(r.fused_beta)
    assert _deg_err(r.fused_beta, r.truth_beta)[m].mean() <= 1.0


def _unanchored() -> FlowProcessorConfig:
    """Flow angles started from beta_p but never re-anchored (gain 0, no paper reset)."""
    off = AxisAnchor(zero_band_rad=0.0, gain=0.0, gate_rad=math.inf)
    return dataclasses.replace(FlowProcessorConfig(), yaw_anchor=off, pitch_anchor=off)


@pytest.mark.parametrize('axis,amp', [('yaw', 20.0), ('pitch', 12.0)])
def test_flow_alone_follows_rendered_turns(axis, amp):
    """Without anchoring, beta_f / alpha_f follow a +-amp deg rendered sweep within 1.0 deg."""
    r = run_rendered(CFG, sample(sweep(amp, period_s=4.0, axis=axis)), flow=_unanchored())
    angle, truth = ('beta', r.truth_beta) if axis == 'yaw' else ('alpha', r.truth_alpha)
    est = r.column('flow', angle)
    m = np.isfinite(est)
    assert m.mean() > 0.85  # all but the 0.5 s of calibration at the start
    err = _deg_err(est, truth)[m]
    assert err.max() <= 1.0


def test_beta_f_drift_with_reanchoring_is_bounded():
    """Over 15 s of sweeping, re-anchored beta_f stays within 0.5 deg of the truth at the end."""
    r = run_rendered(CFG, sample(sweep(15.0, period_s=3.0, cycles=5)))
    bf = r.column('flow', 'beta')
    tail = slice(len(r.t) - 30, len(r.t))
    assert np.nanmax(_deg_err(bf, r.truth_beta)[tail]) <= 0.5
