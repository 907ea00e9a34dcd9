"""headchair_estimate's flow + fusion stage: columns on rendered frames, odd stamps, no face."""
from __future__ import annotations

import math

import numpy as np

from headchair_vision.core import FrameProcessor, RenderConfig
from headchair_vision.core.flow_stage import FlowFusionStage
from headchair_vision.core.sequences import Keyframe, render_sequence, sample

CFG = RenderConfig()
SCRIPT = [Keyframe(0, 0, 0.8, ramp_s=0), Keyframe(12, 8, 0.8, ramp_s=0.6),
          Keyframe(12, 8, 0.4, ramp_s=0, face_visible=False), Keyframe(0, 0, 0.8)]


def _columns(stamp_of=lambda fp: fp.t):
    proc, stage = FrameProcessor(), FlowFusionStage()
    rows = []
    for fp, img in render_sequence(CFG, sample(SCRIPT)):
        res = proc.process(img, stamp_of(fp), CFG.camera_matrix)
        rows.append((fp, stage.columns(img, stamp_of(fp), CFG.camera_matrix, res)))
    return rows


def test_columns_follow_the_ground_truth_and_go_nan_without_face():
    """alpha, beta_f and fused beta within 1 deg of the truth; NaN 0.2 s after the face left."""
    rows = _columns()
    held = [(fp, c) for fp, c in rows if fp.settled and fp.pose.face_visible and fp.t > 0.7]
    assert held
    for fp, c in held:
        assert abs(c['beta_deg'] - fp.pose.yaw_deg) <= 1.0
        assert abs(c['beta_f_deg'] - fp.pose.yaw_deg) <= 1.0
        assert abs(c['alpha_deg'] - fp.pose.pitch_deg) <= 1.0
    gone = [c for fp, c in rows if not fp.pose.face_visible]
    assert all(math.isnan(c['beta_deg']) and math.isnan(c['alpha_deg']) for c in gone[7:])
    assert all(math.isnan(c['beta_f_deg']) for c in gone)


def test_repeated_stamps_are_still_fused():
    """A container that stamps every frame 0 still gets fused beta on every calibrated frame."""
    rows = _columns(stamp_of=lambda fp: 0.0)
    fused = np.array([c['beta_deg'] for fp, c in rows if fp.pose.face_visible and fp.t > 0.7])
    assert np.isfinite(fused).mean() > 0.95
