"""The 68-point landmark eye localizer (eye_localizer: landmarks) on rendered ground truth."""
from __future__ import annotations

import numpy as np
import pytest

from headchair_vision.core.errors import VisionError
from headchair_vision.core.landmarks import LandmarkLocalizer, box_from_ellipse
from headchair_vision.core.pipeline import FrameProcessor, ProcessorConfig
from headchair_vision.core.render import Pose, RenderConfig, render_frame, true_eye_pixels
from headchair_vision.core.skin import equalized_luminance, skin_face


def test_missing_model_is_a_clear_error(tmp_path):
    """No model file: a VisionError that names the Debian package and the template fallback."""
    with pytest.raises(VisionError, match='libdlib-data.*template'):
        LandmarkLocalizer(str(tmp_path / 'none.dat'))


def test_landmark_eye_centres_stay_on_the_eyes_while_the_head_turns():
    """Yaw -20..20°, tracked from frame to frame: the eye centres stay on the eyes.

    They keep their neutral offset to the true pupils within 0.7 px (320x240, ~1.15° of yaw per
    px).
    """
    cfg = RenderConfig(noise_sigma=3.0)
    fit = LandmarkLocalizer()
    gray = equalized_luminance(render_frame(cfg, Pose()))
    lm = fit.refine(gray, box_from_ellipse(skin_face(render_frame(cfg, Pose()), 2)[0]))
    offsets = []
    yaws = np.r_[np.arange(0.0, -20.1, -2.0), np.arange(-18.0, 20.1, 2.0)]   # 2° a frame
    for i, yaw in enumerate(yaws):
        pose = Pose(yaw_deg=float(yaw))
        lm = fit.fit(equalized_luminance(render_frame(cfg, pose, i)), lm.box())
        truth = true_eye_pixels(cfg, pose)
        offsets.append(np.r_[lm.right_eye - truth[0], lm.left_eye - truth[1]])
    offsets = np.array(offsets)
    drift = np.abs(offsets - offsets[0])                        # against the neutral frame
    assert np.abs(offsets[0]).max() < 2.0                         # on the eye at all
    assert drift.max() <= 0.7 and np.median(drift) <= 0.25


def test_pipeline_with_landmarks_meets_the_static_targets(renders):
    """The whole pipeline with eye_localizer=landmarks: valid on ≥ 98 %, MAE ≤ 1°, max ≤ 2°."""
    cfg, frames = renders.rendered('static_quick')
    proc = FrameProcessor(ProcessorConfig(eye_localizer='landmarks'))
    results = [(fp, proc.process(img, fp.t, cfg.camera_matrix)) for fp, img in frames]
    errs, valid, visible = renders.yaw_errors(cfg, results)
    assert valid >= 0.98 * visible
    assert errs.mean() <= 1.0 and errs.max() <= 2.0
    assert all(res.landmarks is not None for _, res in results if res.eyes_found)
