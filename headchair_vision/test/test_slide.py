"""A sideways slide of the whole head, with no turn, as headchair_estimate sees it.

A user leaning sideways in the chair moves the head without turning it. The paper's two-eye
model (and the optical flow solved about the same pivot) reads that as a turn: before the
'head_slide' check (core/slide_check.py), a slow 60 mm slide was reported valid as a turn of up
to 26.7° (β_p) and 33° (fused β), so the chair would have turned. The case follows the user's
protocol: neutral, the calibration turn (±15°, from which the check learns that this face's
outline stays put while its eyes swing), then the slide. Measured at the public CSV columns.
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from headchair_vision.core.gt_cases import CAMERAS, GTCase
from headchair_vision.core.gt_eval import WRONG_DEG, CaseScore, evaluate_case, read_csv
from headchair_vision.core.head_scene import HeadScene
from headchair_vision.core.plausibility import Estimate, Plausibility
from headchair_vision.core.render import RenderConfig


def _slide(tmp_path_factory, camera: int):
    cv2.setNumThreads(1)
    work = tmp_path_factory.mktemp('slide')
    scene = HeadScene(RenderConfig(**CAMERAS[camera][1]), face='astronaut')
    score: CaseScore = evaluate_case(GTCase('astronaut/slow_slide', scene, 'slow_slide', 10.0),
                                     work)
    return score, read_csv(work / 'truth.csv'), read_csv(work / 'estimate.csv')


@pytest.fixture(scope='module')
def slide(tmp_path_factory):
    return _slide(tmp_path_factory, 0)


@pytest.fixture(scope='module', params=[0, 2], ids=['cluttered', 'skin wall'])
def any_slide(request, tmp_path_factory):
    """The slide on the cluttered background (skin outline) and on a skin-coloured wall.

    On the wall the face is found by Haar and has no skin outline: the body below the face is
    the witness (core/body_shift.py). Before it, all 29 frames slid more than 20 mm were valid
    there and more than 10° off.
    """
    return _slide(tmp_path_factory, request.param)


def test_a_sideways_slide_is_not_reported_as_a_turn(any_slide):
    """No valid frame more than 10° off, and nothing valid once the head has slid 20 mm."""
    score, truth, est = any_slide
    assert score.wrong_total == 0, f'{score.wrong_total} frames valid more than {WRONG_DEG}° off'
    slid = truth['shift_mm'] > 20.0
    assert slid.sum() >= 15
    for col in ('beta_p_deg', 'beta_deg'):
        valid = np.isfinite(est[col][slid])
        assert not valid.any(), f'{col} valid on {valid.sum()} frames of a slide of > 20 mm'


def test_the_turns_and_the_head_in_place_are_still_read(slide):
    """Every frame before and after the slide has β_p: the still ones within 1°, turns 2°."""
    _, truth, est = slide
    in_place = truth['shift_mm'] < 0.5
    assert in_place.sum() >= 60
    err = np.abs(est['beta_p_deg'][in_place] - truth['yaw_deg'][in_place])
    assert np.isfinite(err).all(), f'{np.isnan(err).sum()} in-place frames without β_p'
    still = truth['yaw_deg'][in_place] == 0.0
    assert err[still].max() < 1.0 and err.max() < 2.0, f'β_p off by up to {err.max():.2f}°'


def _frame(plaus: Plausibility, t: float, beta_deg: float, mid_x: float, outline_x: float):
    right, left = np.array([mid_x - 16.0, 100.0]), np.array([mid_x + 16.0, 100.0])
    est = Estimate(t, right, left, np.radians(beta_deg), 0.0, 0.0, None, outline_x)
    return plaus.verdict(est, 32.0)


@pytest.mark.parametrize('outline_follows,armed', [(0.2, True), (0.95, False)])
def test_the_check_arms_only_where_the_outline_stayed_put_in_turns(outline_follows, armed):
    """A head (outline still in turns) is armed; a flat card (outline moves) is never judged."""
    p = Plausibility()
    t = 0.0
    for _ in range(3):                                   # neutral: the reference
        t += 0.1
        assert _frame(p, t, 0.0, 160.0, 160.0) == ()
    for k in range(1, 10):                               # the calibration turn
        t += 0.1
        shift = 2.0 * k
        assert _frame(p, t, 3.0 * k, 160.0 + shift, 160.0 + outline_follows * shift) == ()
    assert p.slide_armed is armed
    for _ in range(3):                                   # back to neutral
        t += 0.1
        _frame(p, t, 0.0, 160.0, 160.0)
    t += 0.1                                             # a slide: outline moves with the eyes
    failed = _frame(p, t, 8.0, 166.0, 165.5)
    assert ('head_slide' in failed) is armed
    assert p.counts['head_slide'] == int(armed)
    p.new_neutral()                                      # another calibration: learn again
    assert p.slide_armed is None
