"""A skin-coloured shirt in dim light joins the face through the neck: the face is still the head.

Measured on the bench's full set (`driving` at 10 fps, 640x480 noisy camera with gamma 1.25):
when the light dropped to gain 0.7 the red shirt became skin to Eq. 1's thresholds, the largest
region grew from the head (225 x 116 px ellipse) to the whole upper body (342 x 329), the eyes
found in it were refused as outside that face, and messi was never found again, at neutral
either: 45.7 % of its face-visible frames had an estimate (100 % with the cut at the neck).
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

from headchair_vision.core.gt_cases import CAMERAS
from headchair_vision.core.head_scene import HeadScene, render_head, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import Pose, RenderConfig
from headchair_vision.core.sequences import Keyframe, sample
from headchair_vision.core.skin import (head_of_region, largest_region, skin_face, skin_mask,
                                        to_ycbcr)
from headchair_vision.core.tracking import EyeStatus

DIM = 0.7


@functools.lru_cache(maxsize=None)
def _scene() -> HeadScene:
    return HeadScene(RenderConfig(**CAMERAS[3][1]), face='messi')


def _width(region: np.ndarray) -> int:
    cols = np.flatnonzero(region.any(axis=0))
    return int(cols[-1] - cols[0] + 1)


def test_the_face_ellipse_stops_at_the_neck_on_a_skin_coloured_shirt():
    scene = _scene()
    lit, _ = skin_face(render_head(scene, Pose()))
    img, truth = render_head_with_truth(scene, Pose(pitch_deg=15.0, gain=DIM))
    merged = largest_region(skin_mask(to_ycbcr(img)))
    assert _width(merged) > 2.0 * lit.l2, 'the shirt is no longer skin here: the test is moot'
    face, region = skin_face(img)
    assert face.l2 <= 1.2 * lit.l2 and face.l1 <= 1.2 * lit.l1, face
    assert _width(region) <= 1.2 * lit.l2
    inside = face.mask(img.shape)
    for x, y in truth.iris_px:
        assert inside[int(round(y)), int(round(x))], 'an eye outside the face ellipse'


def test_a_head_over_its_neck_alone_or_a_wall_is_left_whole():
    img = render_head(_scene(), Pose())
    region = largest_region(skin_mask(to_ycbcr(img)))
    assert np.array_equal(head_of_region(region), region)
    wall = np.full((120, 160), 255, np.uint8)
    assert np.array_equal(head_of_region(wall), wall)


def test_a_drawn_head_neck_and_shoulders_keeps_head_and_neck():
    mask = np.zeros((240, 320), np.uint8)
    cv2.ellipse(mask, (160, 70), (30, 40), 0, 0, 360, 255, -1)       # head, 60 px wide
    mask[105:150, 145:175] = 255                                      # neck, 30 px
    mask[150:240, 60:260] = 255                                       # shoulders, 200 px
    head = head_of_region(mask)
    rows = np.flatnonzero(head.any(axis=1))
    assert rows[0] == 30 and 140 <= rows[-1] < 152, (rows[0], rows[-1])
    assert _width(head) == 61


def test_eyes_found_again_at_neutral_after_the_light_drops():
    """Neutral in full light, the face gone for 0.5 s, back at neutral in dim light (10 fps)."""
    cv2.setNumThreads(1)
    scene, k = _scene(), _scene().camera.camera_matrix
    script = [Keyframe(0.0, 0.0, 1.5, ramp_s=0.0),
              Keyframe(0.0, 0.0, 0.5, ramp_s=0.0, gain=DIM, face_visible=False),
              Keyframe(0.0, 0.0, 1.5, ramp_s=0.0, gain=DIM)]
    proc = FrameProcessor()
    back, measured, errors = 0, 0, []
    for fp in sample(script, 10.0):
        res = proc.process(render_head(scene, fp.pose, fp.frame), fp.t, k)
        if fp.t < 2.0 or not fp.pose.face_visible:
            continue
        back += 1
        measured += res.right_status == res.left_status == EyeStatus.MEASURED
        if np.isfinite(res.beta_p):
            errors.append(abs(float(np.degrees(res.beta_p))))
    assert proc.calibration is not None
    assert measured >= back - 2, f'eyes measured on {measured} of {back} frames back in view'
    assert len(errors) >= back - 4 and max(errors) <= 1.0, errors
