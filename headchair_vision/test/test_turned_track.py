"""A turned head stays tracked: the templates fit each eye of a 20° turn, glasses included."""
from __future__ import annotations

import functools
from typing import List, Tuple

import cv2
import numpy as np
import pytest

from headchair_vision.core.faces import FACES
from headchair_vision.core.gt_cases import CAMERAS, full_set_case
from headchair_vision.core.gt_eval import evaluate_case
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.sequences import Keyframe, sample
from headchair_vision.core.tracking import EyeStatus

# Neutral (the calibration), the calibration turn, then 1 s holds at +20° and -20°, at 30 fps.
SCRIPT = [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0), Keyframe(15.0, 0.0, 0.5),
          Keyframe(-15.0, 0.0, 0.5, ramp_s=0.8), Keyframe(0.0, 0.0, 0.5),
          Keyframe(20.0, 0.0, 1.0), Keyframe(0.0, 0.0, 0.5), Keyframe(-20.0, 0.0, 1.0, ramp_s=1.0)]


@functools.lru_cache(maxsize=None)
def _held(face: str) -> Tuple[int, List[float], List[float]]:
    """Frames held at ±20°; the farther eye's error (px) of each measured, β_p's of each valid."""
    cv2.setNumThreads(1)
    cfg = RenderConfig(**CAMERAS[0][1])
    scene = HeadScene(cfg, face=face)
    proc = FrameProcessor()
    held, errors, beta_errors = 0, [], []
    for fp in sample(SCRIPT, 30.0):
        img, truth = render_head_with_truth(scene, fp.pose, fp.frame)
        res = proc.process(img, fp.t, cfg.camera_matrix)
        if abs(abs(fp.pose.yaw_deg) - 20.0) > 1e-6:
            continue
        held += 1
        if res.right_status == res.left_status == EyeStatus.MEASURED:
            eyes = np.array([res.right_eye, res.left_eye])
            errors.append(float(np.abs(eyes - truth.iris_px).max()))
        if np.isfinite(res.beta_p):
            beta_errors.append(abs(float(np.degrees(res.beta_p)) - fp.pose.yaw_deg))
    assert proc.calibration is not None, f'{face}: never calibrated'
    return held, errors, beta_errors


def test_glasses_on_a_curved_head_stay_tracked_through_20_degree_holds():
    """astro_c (glasses, 320x240): before, 30 of the 61 held frames were measured (-20° only).

    At 17-20° neither template shape matched both eyes (flat 0.69 / 0.42, curved 0.62 / 0.66)
    and the templates were shrunk in height too for the turned pair's shorter distance; the
    track was lost and not found again until the head came back to 10°. Measured now: 59
    (58 valid), β_p within 2.0° of the truth on every valid one (-20°: 0.34°, before 1.42°).
    """
    held, errors, beta_errors = _held('astro_c')
    assert held == 61
    assert len(errors) >= 56, f'{len(errors)} of {held} held frames measured'
    assert len(beta_errors) >= 54, f'{len(beta_errors)} of {held} held frames valid'
    assert max(beta_errors) <= 2.5, f'a valid β_p {max(beta_errors):.2f}° off'


@pytest.mark.parametrize('face', [f for f in FACES if f != 'astro_c'])
def test_other_faces_keep_every_held_frame(face):
    """The other faces were measured on every held frame before; they still are, as closely."""
    bound = {'messi': 6.5, 'messi_b': 6.5}.get(face, 1.5)   # their labels: docs/accuracy.md
    held, errors, _ = _held(face)
    assert len(errors) == held, f'{face}: {len(errors)} of {held} held frames measured'
    assert max(errors) <= bound, f'{face}: an eye measured {max(errors):.2f} px off its iris'


def test_an_eye_taken_onto_a_boards_edge_is_no_measurement():
    """astro_b at 30 fps, a board sliding over its 10° hold (the full set's occlusion_exit).

    The board's edge reached the right eye first: that eye's best match jumped 4.6 px onto it
    while the left one stayed, and without the rigid check the frame was valid at 17.8° (7.8°
    off). Measured with the check: β_p max 4.66° (a 3.3° scale error on the whole 10° hold,
    the same before this fallback), never more than 10° off.
    """
    cv2.setNumThreads(1)
    s = evaluate_case(full_set_case('astro_b', 'occlusion_exit'))
    assert s.wrong_valid['beta_p_deg'] == 0
    assert s.max('beta_p_deg') <= 5.0, f"β_p max {s.max('beta_p_deg'):.2f}°"
