"""A neutral eye pair narrower than any pupil pair of its face does not scale the angles up.

β_p reads the eye midpoint's shift against ρ times the tracked pair's distance. messi's tracked
points are its dark inner eye corners, 0.65-0.74 of its irises' distance on four of the eight
cameras of the sets; with no calibration turn in the input (a nod, a drive) nothing fitted ρ and
every angle was read 1.36-1.50 times too large: a turn of the chair faster than the head asked.
"""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from headchair_vision.core.calibration import Calibration
from headchair_vision.core.geometry import (MIN_PUPILS_PER_FACE_WIDTH, HeadGeometry,
                                            face_width_geometry)
from headchair_vision.core.gt_cases import CAMERAS, OTHER_CAMERAS, GTCase
from headchair_vision.core.gt_eval import evaluate_case
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import Pose, RenderConfig


def test_only_a_pair_narrower_than_a_pupil_pair_lengthens_the_lever() -> None:
    """By the least the face allows; a pupil-wide pair and a missing face width change nothing."""
    g = face_width_geometry(30.0, 100.0, 63.0, 100.0)
    assert g is not None and g.source == 'face width' and g.eye_distance_mm == 63.0
    assert g.pivot_behind_mm == pytest.approx(100.0 * MIN_PUPILS_PER_FACE_WIDTH / 0.30)
    assert '0.30 face widths apart' in g.describe()
    for pair in (MIN_PUPILS_PER_FACE_WIDTH * 100.0, 45.0):
        assert face_width_geometry(pair, 100.0, 63.0, 100.0) is None
    assert face_width_geometry(30.0, math.nan, 63.0, 100.0) is None
    assert face_width_geometry(30.0, 0.0, 63.0, 100.0) is None


def test_the_face_width_lever_is_kept_in_the_calibration_file(tmp_path) -> None:
    g = face_width_geometry(31.0, 100.0, 63.0, 100.0)
    t = np.full((36, 50), 128, np.uint8)
    t[10:20, 20:30] = 20
    cal = Calibration(np.array([100.0, 80.0]), np.array([131.0, 80.0]), np.eye(3), t, t, g)
    cal.save(tmp_path / 'c.npz')
    back = Calibration.load(tmp_path / 'c.npz').geometry
    assert (back.source, back.pivot_behind_mm, back.eye_points_per_face_width) == \
        (g.source, g.pivot_behind_mm, g.eye_points_per_face_width)


def _calibrated(face: str, cam: dict) -> FrameProcessor:
    """vision_node's path: a still neutral head, then a calibrate request."""
    cfg = RenderConfig(**cam)
    img, _ = render_head_with_truth(HeadScene(cfg, face=face), Pose())
    proc = FrameProcessor()
    for i in range(6):
        proc.process(img, 0.1 * i, cfg.camera_matrix)
    proc.calibrate_now()
    return proc


@pytest.mark.parametrize('face, camera, narrow', [
    ('messi', OTHER_CAMERAS[0][1], True),      # its pair 0.30 face widths apart (irises 0.43)
    ('astronaut', OTHER_CAMERAS[0][1], False),
    ('astro_c', CAMERAS[1][1], False),         # its pair slightly outside its irises
])
def test_a_calibrate_request_judges_the_neutral_pair_against_the_face(face, camera, narrow):
    cv2.setNumThreads(1)
    proc = _calibrated(face, camera)
    g = proc.geometry
    if not narrow:
        assert g.source == 'assumed' and g.pivot_behind_mm == 100.0
        return
    assert g.source == 'face width' and g.eye_points_per_face_width < MIN_PUPILS_PER_FACE_WIDTH
    true_lever = 100.0 * 60.0 / 42.4           # this camera's pivot over the tracked 42.4 px
    assert 1.2 * 100.0 < g.pivot_behind_mm <= 1.05 * true_lever


def test_the_haar_face_width_is_read_on_the_frame_as_shot_where_equalized_hides_it() -> None:
    """astro_b at 320x240: the cascade finds no face on the equalized neutral, one as shot.

    That is so on the neutral frames of 21 of the 40 face x camera pairs of the sets (astro_b
    on all 8 cameras, messi_b on 7), and there no pair, however narrow, was judged against the
    face. A pair at 0.3 face widths (inner eye corners) now lengthens the lever.
    """
    cv2.setNumThreads(1)
    proc = _calibrated('astro_b', CAMERAS[0][1])
    cal = proc.calibration
    assert proc.geometry.source == 'assumed'          # its own pair is on the irises
    assert proc._haar.locate(proc.last_gray) is None    # equalized: no face for the cascade
    mid, half = 0.5 * (cal.right_eye + cal.left_eye), 0.5 * (cal.left_eye - cal.right_eye)
    narrow = dataclasses.replace(cal, right_eye=mid - 0.6 * half, left_eye=mid + 0.6 * half)
    g = proc._sized(narrow, proc.last_gray).geometry
    assert g is not None and g.source == 'face width', g
    assert g.eye_points_per_face_width < MIN_PUPILS_PER_FACE_WIDTH


def test_only_a_measured_geometry_survives_a_calibrate_request() -> None:
    """A file saved with ``--geometry assumed`` holds the assumed head: it must not skip the check.

    Before, any loaded geometry but a face-width one was kept across calibrate requests, so such
    a file left messi's narrow pair scaling every angle up for as long as the node ran.
    """
    cv2.setNumThreads(1)
    proc = _calibrated('messi', OTHER_CAMERAS[0][1])
    lever = proc.geometry.pivot_behind_mm
    proc.apply_calibration(proc.calibration.with_geometry(HeadGeometry(63.0, 100.0)))
    proc.calibrate_now()
    assert proc.geometry.source == 'face width'
    assert proc.geometry.pivot_behind_mm == pytest.approx(lever, rel=0.05)
    turn = HeadGeometry(63.0, 90.0, 'turn', frames=40, turn_deg=(-15.0, 15.0), residual_px=0.3)
    proc.apply_calibration(proc.calibration.with_geometry(turn))
    proc.calibrate_now()
    assert proc.geometry == turn


def test_nods_and_turns_without_a_calibration_turn_are_not_scaled_up() -> None:
    """messi nodding and turning 5-15° (no turn reaches 10° each way) on the long focal length.

    Measured before: fused β gain 1.36, α gain 1.50, a 6° nod read 9.7°, one frame that would
    have turned the chair unasked. Now 1.15 / 1.23 (the floor of a pupil pair, 0.40 face widths,
    under this face's 0.43, leaves them a little large).
    """
    cv2.setNumThreads(1)
    label, cam = OTHER_CAMERAS[0]
    case = GTCase(f'messi/pitch@10fps [{label}]',     # as bench --other-cameras seeds it
                  HeadScene(RenderConfig(seed=100 + 7 + 3, **cam), face='messi'), 'pitch', 10.0)
    s = evaluate_case(case)
    assert s.wrong_total == 0 and not any(s.unasked.values()), s.unasked
    gains = (s.gain('beta_deg'), s.gain('alpha_deg'))
    assert gains[0] <= 1.2 and gains[1] <= 1.3, gains
