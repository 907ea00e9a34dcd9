"""headchair_estimate meets the accuracy targets on every face of the 3D-head ground truth.

The set (core.gt_cases.accuracy_test_set): each face on the curved 3D head, once in a 10 s
sequence (neutral, ±20° yaw holds, pitch holds, a board over the face, the head out of the
frame and back, a last turn) at 10 fps
with a different camera each (320x240 / 640x480, f 260-560 px, 550-700 mm, off-axis, grey /
cluttered / skin / noisy walls, noise, JPEG, gamma), two faces also in a sweep that starts right
after the first frame; and the true pivot at 80 / 120 mm and IPD at 58 / 68 mm on every face
(``geometry_short`` at 10 fps, 320x240: the astronaut rows measure the geometry alone, whose eyes
the tracker finds; on the other faces a pair tracked off the irises shows too). The estimator
is run as a user runs it (headchair_estimate on a folder of frames, with the camera's
intrinsics). Targets not yet met by the estimator are marked xfail(strict) with the value
measured, so a change that meets one shows up as XPASS and must remove its mark.
"""
from __future__ import annotations

import functools
import math
from typing import Dict, Tuple

import cv2
import numpy as np
import pytest
from headchair_control.core.kinematic import KinematicParams, dead_zone

from headchair_vision.core import gt_eval
from headchair_vision.core.gt_cases import accuracy_test_set, full_set_case, geometry_cases
from headchair_vision.core.gt_eval import TARGETS, CaseScore, evaluate_case, meets, per_face

SETS = ('astronaut', 'messi', 'astro_b', 'astro_c', 'messi_b', 'pooled')
GEOMETRY = tuple(f'{face} {label}' for face in SETS[:-1]
                 for label in ('pivot 80 mm', 'pivot 120 mm', 'IPD 58 mm', 'IPD 68 mm'))

# (set, target) -> the value measured (bench/accuracy_multiface.py --test-set) for each target
# the estimator does not meet yet.
MISSED: Dict[Tuple[str, str], str] = {
    ('astronaut', 'beta_p_coverage'): 'measured 95.4 vs target >= 98',
    ('astronaut', 'beta_coverage'): 'measured 95.4 vs target >= 98',
    ('messi', 'beta_p_mae'): 'measured 0.831 vs target <= 0.75',
    ('messi', 'beta_p_coverage'): 'measured 93.9 vs target >= 98',
    ('messi', 'beta_coverage'): 'measured 93.9 vs target >= 98',
    ('astro_b', 'beta_p_coverage'): 'measured 83.5 vs target >= 98',
    ('astro_b', 'beta_coverage'): 'measured 83.5 vs target >= 98',
    ('astro_c', 'beta_p_coverage'): 'measured 93.1 vs target >= 98',
    ('astro_c', 'beta_coverage'): 'measured 93.1 vs target >= 98',
    ('messi_b', 'beta_p_mae'): 'measured 1.14 vs target <= 0.75',
    ('messi_b', 'beta_p_max'): 'measured 3.20 vs target <= 3',
    ('messi_b', 'beta_mae'): 'measured 1.13 vs target <= 0.75',
    ('messi_b', 'beta_max'): 'measured 3.20 vs target <= 3',
    ('messi_b', 'beta_p_coverage'): 'measured 93.1 vs target >= 98',
    ('messi_b', 'beta_coverage'): 'measured 93.1 vs target >= 98',
    ('pooled', 'beta_p_max'): 'measured 3.20 vs target <= 3',
    ('pooled', 'beta_max'): 'measured 3.20 vs target <= 3',
    ('pooled', 'beta_p_coverage'): 'measured 92.1 vs target >= 98',
    ('pooled', 'beta_coverage'): 'measured 92.1 vs target >= 98',
}
GEOMETRY_MISSED: Dict[Tuple[str, str], str] = {
    ('astro_c pivot 80 mm', 'beta_p_max'): 'measured 4.46 vs target <= 3',
    ('astro_c pivot 80 mm', 'beta_max'): 'measured 4.87 vs target <= 3',
    # Since its neutral is frame 0 (not frame 11, 1.3° into the first turn): the template track
    # then fits ρ 2.46 for a true 1.72 (docs/accuracy.md, 2026-12-24 night).
    ('astro_c IPD 58 mm', 'beta_p_max'): 'measured 6.82 vs target <= 3',
    ('astro_c IPD 58 mm', 'beta_max'): 'measured 6.31 vs target <= 3',
    ('messi_b pivot 80 mm', 'beta_p_max'): 'no estimate: no neutral pair either side of the face',
    ('messi_b pivot 80 mm', 'beta_max'): 'no estimate: no neutral pair either side of the face',
    ('messi_b pivot 120 mm', 'beta_p_max'): 'no estimate: no neutral pair either side of the face',
    ('messi_b pivot 120 mm', 'beta_max'): 'no estimate: no neutral pair either side of the face',
    # Since the brow check also looks beside straight below (2026-12-25, last): a neutral at
    # frame 0, fused max 2.49°.
    ('messi_b IPD 58 mm', 'beta_p_max'): 'measured 4.66 vs target <= 3',
    ('messi_b IPD 68 mm', 'beta_p_max'): 'no estimate: no neutral (eyes found only on a turn)',
    ('messi_b IPD 68 mm', 'beta_max'): 'no estimate: no neutral (eyes found only on a turn)',
}


@functools.lru_cache(maxsize=1)
def scores() -> Dict[str, CaseScore]:
    cv2.setNumThreads(1)
    return per_face(accuracy_test_set())


@functools.lru_cache(maxsize=1)
def geometry_scores() -> Dict[str, CaseScore]:
    cv2.setNumThreads(1)
    out = {}
    for face in SETS[:-1]:
        for case in geometry_cases(face, 'geometry_short', 10.0):
            out[f"{face} {case.name.split('[')[-1][:-1]}"] = evaluate_case(case)
    return out


def _params(sets, keys, missed):
    out = []
    for name in sets:
        for key in keys:
            marks = ()
            if (name, key) in missed:
                marks = pytest.mark.xfail(strict=True, reason=missed[(name, key)])
            out.append(pytest.param(name, key, marks=marks, id=f'{name}-{key}'))
    return out


@pytest.mark.parametrize('name,key', _params(SETS, list(TARGETS), MISSED))
def test_target_per_face_and_pooled(name, key):
    ok, value = meets(key, scores()[name])
    label, _, bound, upper = TARGETS[key]
    assert ok, f'{name}: {label} = {value:.3f}, target {"<=" if upper else ">="} {bound}'


@pytest.mark.parametrize('name,key', _params(GEOMETRY, ('beta_p_max', 'beta_max', 'no_wrong_valid',
                                                        'no_unasked_motion'), GEOMETRY_MISSED))
def test_max_error_with_other_pivots_and_ipds(name, key):
    """The per-user geometry keeps max ≤ 3° with the pivot at 80 / 120 mm and IPD 58 / 68 mm.

    On every face, and no frame more than 10° off, nor one that would move the chair unasked, is
    reported valid.
    """
    ok, value = meets(key, geometry_scores()[name])
    label, _, bound, _ = TARGETS[key]
    assert ok, f'{name}: {label} = {value:.3f}, target <= {bound}'


# Coverage the estimator reached on the set (β_p on face-visible frames, %), one point below the
# measured value: a change that loses the eyes in turns again fails here, whatever the targets say.
COVERAGE_FLOOR = {'astronaut': 94.3, 'messi': 92.9, 'astro_b': 82.5, 'astro_c': 92.1,
                  'messi_b': 92.1, 'pooled': 91.1}


# The max (3° at 20°) as a scale: the chair turns within ±15 % of the rate the head asks.
GAIN_BOUNDS = (0.85, 1.15)


@pytest.mark.parametrize('name', SETS)
def test_the_chair_turns_at_the_rate_the_head_asks(name):
    """Fused β is neither scaled up nor down: a wrong lever would turn the chair too fast.

    MAE pools the many small angles; the gain is read where the head is turned 5-20°.
    """
    gain = scores()[name].gain('beta_deg')
    assert GAIN_BOUNDS[0] <= gain <= GAIN_BOUNDS[1], f'{name}: fused β gain {gain:.3f}'


@pytest.mark.parametrize('name', SETS)
def test_coverage_does_not_fall_back(name):
    """astro_b and astro_c keep both eyes through the ±20° holds once the shape is learnt."""
    value = scores()[name].coverage('beta_p_deg')
    assert value >= COVERAGE_FLOOR[name], f'{name}: β_p on {value:.1f} % of face-visible frames'


# Cases of the bench's full set (bench/accuracy_multiface.py, the same cameras and noise) that
# were reported valid and far off: (face, script) -> the least β_p coverage (%) they now reach.
TILTED_TURNS = {
    ('messi', 'pitch'): 95.0,       # was 101 frames valid > 10° off (ρ 1.23 from the irises)
    ('astro_b', 'driving'): 65.0,   # was 63 frames, α 26° for 15° (ρ 1.07)
    # was 22 frames (its neutral pair: the right eye's outer glasses rim and the nose bridge);
    # no pair of it is either side of the face's axis now, so no neutral and no estimate
    ('messi_b', 'driving'): 0.0,
}


@pytest.mark.parametrize('face,script', [pytest.param(*key, id=f'{key[0]}-{key[1]}')
                                         for key in TILTED_TURNS])
def test_no_frame_far_off_is_valid_when_the_head_turns_tilted(face, script):
    """Turns made with the head pitched, and pitch holds with little yaw: no wrong geometry.

    The offline refinement used to take a ratio no head has (pivot 67-77 mm at 63 mm) from
    tracks whose matches gave none: every angle was then 1.4-1.7 times too large and reported
    valid. Now such a ratio is refused and the irises are fitted only where the matches were.
    """
    cv2.setNumThreads(1)
    s = evaluate_case(full_set_case(face, script))
    assert s.coverage('beta_p_deg') >= TILTED_TURNS[(face, script)], s.coverage('beta_p_deg')
    assert s.wrong_total == 0, s.wrong_valid


def test_the_set_has_face_visible_and_no_face_frames_on_every_face():
    """The targets are only meaningful if each face has scored frames of every kind."""
    for name in SETS:
        s = scores()[name]
        assert s.visible >= 60 and s.no_face >= 3, name
        assert s.alpha_scored >= 5 or scores()[name].coverage('beta_deg') < 50, name


def test_unasked_motion_is_scored_with_the_kinematic_laws_own_thresholds():
    """The score's gate and dead zone are the ones the chair runs with, not a copy that drifts.

    The vectorised dead zone of the score is the law's own (kinematic.dead_zone) on every side.
    """
    p = KinematicParams()
    assert gt_eval.ALPHA_GO_DEG == pytest.approx(math.degrees(p.alpha_go))
    assert gt_eval.ALPHA_STOP_DEG == pytest.approx(math.degrees(p.alpha_stop))
    assert gt_eval.DEAD_ZONE_DEG == pytest.approx(math.degrees(p.beta_dead_zone))
    betas = np.array([-20.0, -4.5, -4.0, -1.0, 0.0, 3.9, 4.0, 7.0, 20.0])
    law = [math.degrees(dead_zone(math.radians(b), p.beta_dead_zone)) for b in betas]
    assert gt_eval._past_dead_zone(betas) == pytest.approx(law)


def test_unasked_motion_counts_what_would_move_the_chair_and_not_what_only_stops_it():
    """A 6° α on a level head starts the chair; a 15° nod read as 0° only keeps it stopped.

    Turning: β more than 3° past the dead zone the other way, or while the head is inside the
    dead zone, counts; a turn read 10° too small, or 2.9° past the dead zone, does not.
    """
    nan = math.nan
    truth = {'pitch_deg': np.array([0.0, 15.0, 3.0, 0.0, 0.0, 0.0, 0.0, 15.0, 0.0]),
             'yaw_deg': np.array([0.0, 0.0, 0.0, 6.0, 0.0, 0.0, 20.0, 0.0, 0.0])}
    est = {'alpha_deg': np.array([6.0, 0.0, 6.0, 0.0, 0.0, 0.0, 0.0, 30.0, nan]),
           'beta_deg': np.array([0.0, 0.0, 0.0, -9.0, 7.5, 6.9, 10.0, 0.0, nan])}
    assert gt_eval.unasked_motion(truth, est) == {'forward': 1, 'turn': 2}


def test_the_gain_is_the_slope_over_turned_heads_only():
    """Frames under 5° (noise) and beyond 20° (outside the targets' range) do not set the scale."""
    truth = {'yaw_deg': np.array([10.0, -10.0, 20.0, 1.0, 40.0, 10.0]),
             'pitch_deg': np.array([10.0, 10.0, 0.0, 1.0, -6.0, 0.0])}
    est = {'beta_deg': np.array([12.0, -12.0, 24.0, 9.0, 0.0, math.nan]),
           'alpha_deg': np.array([5.0, 5.0, 0.0, 7.0, -3.0, 0.0])}
    sums = gt_eval.scale_sums(truth, est)
    assert sums['beta_deg'][0] / sums['beta_deg'][1] == pytest.approx(1.2)
    assert sums['alpha_deg'][0] / sums['alpha_deg'][1] == pytest.approx(0.5)
