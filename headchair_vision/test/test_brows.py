"""A pair acquired on the brows is moved onto the eyes under it; a pair on the eyes stays."""
from __future__ import annotations

import functools
import math
from typing import Tuple

import cv2
import numpy as np
import pytest

from headchair_vision.core.brows import eyes_below_brows
from headchair_vision.core.eyes import EyePair
from headchair_vision.core.faces import FACES
from headchair_vision.core.gt_cases import (CAMERAS, OTHER_CAMERAS, GTCase, multiface_cases,
                                            render_case)
from headchair_vision.core.gt_eval import evaluate_case
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import Pose, RenderConfig

POSES = ((0.0, 0.0), (15.0, 0.0), (-15.0, 0.0), (0.0, 10.0))     # (yaw, pitch) deg
BROW_HEIGHT = 0.43        # messi_b's acquired brows above its irises, eye distances


@functools.lru_cache(maxsize=None)
def _frame(face: str, camera: int, pose: Tuple[float, float]):
    scene = HeadScene(RenderConfig(**CAMERAS[camera][1]), face=face)
    img, truth = render_head_with_truth(scene, Pose(yaw_deg=pose[0], pitch_deg=pose[1]))
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), truth.iris_px


def _error(pair: EyePair, irises: np.ndarray) -> float:
    """The farther eye's distance from its iris, in eye distances."""
    d = float(np.linalg.norm(irises[1] - irises[0]))
    return max(float(np.linalg.norm(pair.right - irises[0])),
               float(np.linalg.norm(pair.left - irises[1]))) / d


@pytest.mark.parametrize('face', list(FACES))
def test_a_pair_on_the_eyes_is_never_moved(face):
    """Every camera of the set, neutral, turned ±15° and pitched 10°: the true irises stay."""
    for camera in range(len(CAMERAS)):
        for pose in POSES:
            gray, irises = _frame(face, camera, pose)
            moved = eyes_below_brows(gray, EyePair(irises[0], irises[1]))
            assert moved is None, (camera, pose, moved)


@pytest.mark.parametrize('face,bound', [('astronaut', 0.06), ('astro_b', 0.04),
                                        ('astro_c', 0.08), ('messi', 0.18), ('messi_b', 0.16)])
def test_a_pair_at_brow_height_is_moved_onto_the_irises(face, bound):
    """A pair 0.43 eye distances above the irises lands within ``bound`` eye distances of them.

    Neutral and pitched, every camera. messi's and messi_b's bounds are wider: their photo's
    iris labels sit off the darkest part of the eye (docs/accuracy.md), not the method's error.
    """
    for camera in range(len(CAMERAS)):
        for pose in (POSES[0], POSES[3]):
            gray, irises = _frame(face, camera, pose)
            up = np.array([0.0, BROW_HEIGHT * float(np.linalg.norm(irises[1] - irises[0]))])
            moved = eyes_below_brows(gray, EyePair(irises[0] - up, irises[1] - up))
            assert moved is not None, (camera, pose)
            assert _error(moved, irises) <= bound, (camera, pose, _error(moved, irises))


def test_messi_b_is_acquired_on_its_eyes_not_its_painted_brows():
    """Through the pipeline: the first pair of messi_b (320x240, glasses, painted brows).

    Was its brows, 0.49 eye distances above the irises; now within 0.22 (on the eye: its right
    label sits on the sclera). The tracked pair stays there while the head holds still.
    """
    case = multiface_cases(['messi_b'], [('static', 10.0)], cameras=(0,))[0]
    proc, k = FrameProcessor(), case.scene.camera.camera_matrix
    errors = []
    for fp, img, truth in render_case(case):
        res = proc.process(img, fp.t, k)
        if res.eyes_found:
            errors.append(_error(EyePair(res.right_eye, res.left_eye), truth.iris_px))
        if fp.frame >= 5:
            break
    assert len(errors) == 6 and max(errors) <= 0.22, errors


def test_a_pair_re_acquired_on_the_brows_after_calibration_is_moved_onto_the_eyes():
    """The brow check also holds for a calibrated user's re-acquisition, not only the first pair.

    astro_b (thick painted brows) on the wide angle (320x240, f240: 29 px between the pupils),
    calibrated at neutral, then nodded 10° when the track is dropped: the user's own neutral
    templates matched its brows, 0.38 eye distances above the irises, and the pair read the
    nod as α ≈ 0 (the demo drive's 15° nods: 28 frames valid with α more than 10° off).
    Each frame is re-acquired, so each is a fresh track that reports nothing yet: its α is the
    one it holds for confirmation (``pending``).
    """
    scene = HeadScene(RenderConfig(seed=116, **OTHER_CAMERAS[1][1]), face='astro_b')
    proc, k = FrameProcessor(), scene.camera.camera_matrix
    for i in range(20):
        proc.process(render_head_with_truth(scene, Pose())[0], 0.1 * i, k)
    assert proc.calibration is not None
    errors, alphas = [], []
    for i in range(3):
        img, truth = render_head_with_truth(scene, Pose(pitch_deg=10.0))
        proc.reacquire()
        res = proc.process(img, 2.0 + 0.1 * i, k)
        assert res.eyes_found
        errors.append(_error(EyePair(res.right_eye, res.left_eye), truth.iris_px))
        assert not res.valid and res.pending is not None
        alphas.append(math.degrees(res.pending[1]))
    assert max(errors) <= 0.1, errors
    assert all(abs(a - 10.0) <= 3.0 for a in alphas), alphas


def test_a_brow_pair_beside_the_eyes_is_moved_too_and_no_nod_is_read_small():
    """astro_b's demo drive on the 640x480 skin wall (its face found by Haar, no skin outline).

    Re-acquired during its 15° nods, the user's own templates matched the brows with the right
    point 0.13 eye distances inward of its iris: straight below it there was only the lid, so
    the pair stayed on the brows and read α ≈ 1° (8 frames valid more than 10° off). The check
    now also looks ±0.15 eye distances to the side where straight below has no eyes.
    """
    cv2.setNumThreads(1)
    label, cam = OTHER_CAMERAS[2]
    case = GTCase(f'astro_b/driving@10fps [{label}]',     # as bench --other-cameras seeds it
                  HeadScene(RenderConfig(seed=100 + 2 * 7 + 2, **cam), face='astro_b'),
                  'driving', 10.0)
    s = evaluate_case(case)
    assert s.wrong_total == 0 and not any(s.unasked.values()), (s.wrong_valid, s.unasked)
    assert s.mae('beta_p_deg') <= 0.3 and s.gain('alpha_deg') >= 0.9
