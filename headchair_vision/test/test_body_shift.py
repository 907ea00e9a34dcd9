"""The body below the face as the witness of a slide: still while the head turns, moving with it.

On a skin-coloured wall the face has no skin outline to judge a slide by; the neck and shoulders
below it are the witness there (core/body_shift.py). Rendered 3D heads with their neck and torso.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from headchair_vision.core.body_shift import BodyShift, lag_correlation
from headchair_vision.core.gt_cases import CAMERAS
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor, ProcessorConfig
from headchair_vision.core.render import Pose, RenderConfig
from headchair_vision.core.skin import Ellipse, equalized_luminance


def _view(scene: HeadScene, pose: Pose, frame: int):
    """BGR frame, its equalized grey and the true iris centres; each frame its own noise, JPEG."""
    img, truth = render_head_with_truth(scene, pose, frame)
    return img, equalized_luminance(img), truth.iris_px


def _face(img: np.ndarray, camera: int) -> Ellipse:
    """The face box vision's localizer gives on the neutral frame (skin or Haar)."""
    k = RenderConfig(**CAMERAS[camera][1]).camera_matrix
    res = FrameProcessor(ProcessorConfig()).process(img, 0.0, k)
    assert res.ellipse is not None
    return res.ellipse


@pytest.mark.parametrize('face', ['astronaut', 'messi_b'])
@pytest.mark.parametrize('camera', [0, 2], ids=['cluttered', 'skin wall'])
def test_the_body_stays_in_turns_and_follows_a_slide(face, camera):
    """15° turns: the body moves < 0.1 of the eyes' shift; slides of 16 and 40 mm: 0.7-1.1.

    (The body is a pivot distance farther from the camera than the eyes: it shifts 0.87 as
    many pixels in a slide.)
    """
    scene = HeadScene(RenderConfig(**CAMERAS[camera][1]), face=face)
    img, gray, iris = _view(scene, Pose(), 0)
    body = BodyShift()
    ref = body.measure(gray, _face(img, camera), 0.0)
    assert math.isfinite(ref)
    mid0 = iris[:, 0].mean()
    for yaw in (15.0, -15.0):
        _, g, eyes = _view(scene, Pose(yaw_deg=yaw), 1 + int(yaw > 0))
        eye_shift = eyes[:, 0].mean() - mid0
        assert abs(eye_shift) > 3.0
        moved = body.measure(g, None, math.radians(yaw)) - ref
        assert abs(moved) < 0.1 * abs(eye_shift), f'yaw {yaw}: body {moved:.2f} px'
    for mm in (16.0, -40.0):
        _, g, eyes = _view(scene, Pose(shift_mm=(mm, 0.0)), 3 + int(mm > 0))
        eye_shift = eyes[:, 0].mean() - mid0
        moved = body.measure(g, None, 0.2)
        assert 0.7 <= (moved - ref) / eye_shift <= 1.1, f'{mm} mm: body {moved - ref:.2f} px, ' \
                                                        f'eyes {eye_shift:.2f} px'


@pytest.mark.parametrize('face', ['astronaut', 'messi', 'astro_b'])
def test_no_false_body_shift_on_the_noisy_camera_in_dim_light(face):
    """640x480 noisy wall, gamma 1.25: the body is NaN or right, never a wrong shift.

    There astro_b's lag curve is flat (0.79-0.83 over ±22 px): before the peak had to stand
    clear by min_margin, its body 'moved' 4.7 px in a -15° turn and 12 px in a pitched turn in
    dim light, and a 16 mm slide of the astronaut read 28 px (true 12.6).
    """
    scene = HeadScene(RenderConfig(**CAMERAS[3][1]), face=face)
    img, gray, iris = _view(scene, Pose(), 0)
    body = BodyShift()
    ref = body.measure(gray, _face(img, 3), 0.0)
    mid0 = iris[:, 0].mean()
    for i, pose in enumerate((Pose(yaw_deg=15.0), Pose(yaw_deg=-15.0),
                              Pose(pitch_deg=15.0, gain=0.7),
                              Pose(yaw_deg=-15.0, pitch_deg=15.0, gain=0.7))):
        _, g, eyes = _view(scene, pose, 1 + i)
        moved = body.measure(g, None, math.radians(pose.yaw_deg or 0.2)) - ref
        eye_shift = max(abs(eyes[:, 0].mean() - mid0), 3.0)
        assert not abs(moved) >= 0.1 * eye_shift, f'{pose}: body {moved:.2f} px'
    for i, mm in enumerate((16.0, -40.0)):
        _, g, eyes = _view(scene, Pose(shift_mm=(mm, 0.0)), 5 + i)
        ratio = (body.measure(g, None, 0.2) - ref) / (eyes[:, 0].mean() - mid0)
        assert math.isnan(ratio) or 0.7 <= ratio <= 1.1, f'{mm} mm: ratio {ratio:.2f}'


def test_no_body_no_reference_no_answer():
    """A band without structure, one cut off by the image bottom, no neutral yet: NaN."""
    flat = np.full((240, 320), 128, np.uint8)
    face = Ellipse(160.0, 100.0, 60.0, 44.0, math.pi / 2)
    body = BodyShift()
    assert math.isnan(body.measure(flat, face, math.radians(10.0)))    # not neutral: no view
    body.measure(flat, face, 0.0)
    assert math.isnan(body.measure(flat, face, 0.0))                    # nothing to align
    low = Ellipse(160.0, 225.0, 60.0, 44.0, math.pi / 2)
    assert math.isnan(BodyShift().measure(flat, low, 0.0))              # band below the image


def test_lag_correlation_is_the_pearson_correlation_of_each_overlap():
    """Every lag's score equals numpy's corrcoef of the overlapping parts."""
    rng = np.random.default_rng(2)
    a = rng.normal(size=90)
    b = np.roll(a, -6) + 0.2 * rng.normal(size=90)
    score = lag_correlation(a, b, 20)
    assert int(np.argmax(score)) - 20 == -6
    for d in (-13, -6, 0, 4, 20):
        x, y = a[max(0, -d):90 - max(0, d)], b[max(0, d):90 - max(0, -d)]
        assert score[d + 20] == pytest.approx(np.corrcoef(x, y)[0, 1], abs=1e-9)
