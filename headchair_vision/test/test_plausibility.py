"""Plausibility verdict: true eye positions of a curved 3D head pass, typical locks on junk fail."""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from headchair_vision.core.calibration import Calibration
from headchair_vision.core.gt_cases import CAMERAS, OTHER_CAMERAS, GTCase, written_case
from headchair_vision.core.gt_eval import evaluate_case, read_csv, run_estimator
from headchair_vision.core.head_scene import HeadScene, head_truth, render_head
from headchair_vision.core.homography import YawEstimator
from headchair_vision.core.pipeline import FrameProcessor, ProcessorConfig
from headchair_vision.core.plausibility import Estimate, Plausibility, PlausibilityConfig
from headchair_vision.core.render import Pose, RenderConfig
from headchair_vision.core.skin import equalized_luminance


@pytest.fixture(scope='module')
def scene():
    """The messi photo on the 3D head, 320x240, off-axis (a face the estimator was not built on)."""
    return HeadScene(RenderConfig(**CAMERAS[0][1]), face='messi')


def _judge(scene, poses, tamper=lambda r, l_, d: (r, l_), dt=0.1, stamps=None):
    """Verdicts of the true iris positions (optionally tampered) of ``poses``, calibrated at 0.

    Frame ``i`` is stamped ``stamps[i]``, or ``i * dt``.
    """
    k = scene.camera.camera_matrix
    neutral = head_truth(scene, Pose()).iris_px
    yaw = YawEstimator()
    yaw.calibrate(neutral[0], neutral[1], k)
    d0 = float(np.hypot(*(neutral[1] - neutral[0])))
    check = Plausibility()
    out = []
    for i, pose in enumerate(poses):
        r, l_ = tamper(*head_truth(scene, pose).iris_px, d0)
        fit = yaw.estimate(r, l_)
        t = stamps[i] if stamps is not None else i * dt
        out.append(check.verdict(Estimate(t, r, l_, fit.beta, fit.alpha, fit.residual_px,
                                          None), d0))
    return out, check


def test_true_eyes_of_a_turning_3d_head_are_plausible(scene):
    """Yaw ±25°, pitch ±10°, small roll, in steps a head makes in 0.1 s: nothing rejected."""
    sweep = np.arange(-25.0, 26.0, 5.0)
    poses = [Pose(yaw_deg=y, pitch_deg=p, roll_deg=p / 3.0)          # back and forth
             for i, p in enumerate((-10.0, 0.0, 10.0))
             for y in (sweep if i % 2 == 0 else sweep[::-1])]
    verdicts, check = _judge(scene, poses)
    assert all(v == () for v in verdicts), verdicts
    assert sum(check.counts.values()) == 0


def test_one_eye_locked_on_the_brow_is_rejected(scene):
    """The left point 0.35 eye distances above the eye (eyebrow): tilt or misfit, every frame."""
    poses = [Pose(yaw_deg=y) for y in (-10.0, 0.0, 10.0)]
    verdicts, check = _judge(scene, poses, lambda r, l_, d: (r, l_ - [0.0, 0.35 * d]))
    assert all(set(v) & {'eye_tilt', 'fit_residual'} for v in verdicts)


def test_both_points_on_one_eye_are_rejected(scene):
    """Two corners of one eye (0.4 eye distances apart) read as a pair: eye distance fails."""
    def same_eye(r, l_, d):
        return r - [0.2 * d, 0.0], r + [0.2 * d, 0.0]
    verdicts, _ = _judge(scene, [Pose(yaw_deg=y) for y in (-5.0, 0.0, 5.0)], same_eye)
    assert all('eye_distance' in v for v in verdicts)


def test_a_jump_faster_than_a_head_turns_is_rejected(scene):
    """0° then 20° one 30-fps frame later (600°/s): the second estimate fails the turn rate."""
    verdicts, check = _judge(scene, [Pose(), Pose(yaw_deg=20.0)], dt=1 / 30.0)
    assert verdicts[0] == () and 'turn_rate' in verdicts[1]
    assert check.counts['turn_rate'] == 1


def test_frames_delivered_bunched_are_not_a_fast_turn(scene):
    """A steady 90°/s turn whose frames arrive in pairs 2 ms apart (a starved player).

    Each frame still holds one 30-fps period of motion (3°); read over 2 ms that is 1500°/s. The
    turn passes; a 20° jump delivered the same way still fails.
    """
    stamps = [0.0, 0.002, 0.067, 0.069, 0.133, 0.135, 0.137]
    poses = [Pose(yaw_deg=3.0 * i) for i in range(6)] + [Pose(yaw_deg=35.0)]
    verdicts, _ = _judge(scene, poses, stamps=stamps)
    assert all(v == () for v in verdicts[:-1]), verdicts
    assert 'turn_rate' in verdicts[-1]


def test_neck_range_and_flow_disagreement():
    """|β| over the neck range fails; β_p 12° away from β_f fails and forgets the rate reference."""
    check = Plausibility(PlausibilityConfig(max_yaw_deg=55.0, max_flow_disagreement_deg=8.0))
    eyes = (np.array([100.0, 100.0]), np.array([131.5, 100.0]))
    est = Estimate(0.0, *eyes, math.radians(-68.75), 0.0, 0.0, None)
    assert 'neck_range' in check.verdict(est, 31.5 * math.cos(math.radians(68.75)))
    assert check.flow_disagreement(math.radians(10.0), math.radians(5.0)) == ()
    assert check.flow_disagreement(math.radians(17.0), math.radians(5.0)) == ('beta',)
    assert check.flow_disagreement(math.radians(17.0), float('nan')) == ()   # no β_f to compare
    # the pitch too: α gates the forward speed (an eye pair stuck on the brows in a 15° nod)
    deg = math.radians
    assert check.flow_disagreement(deg(5.0), deg(5.0), deg(1.0), deg(15.0)) == ('alpha',)
    assert check.flow_disagreement(deg(17.0), deg(5.0), deg(1.0), deg(15.0)) == ('beta', 'alpha')
    assert check.flow_disagreement(deg(5.0), deg(5.0), deg(8.0), deg(15.0)) == ()
    assert check.flow_disagreement(deg(5.0), deg(5.0), deg(1.0), float('nan')) == ()
    assert check.counts['flow_disagreement'] == 3 and check.counts['neck_range'] == 1


def test_a_calibration_from_another_seat_gives_no_estimate_instead_of_a_wrong_one(scene):
    """Neutral captured at 600 mm, user now at 900 mm: eye distance 0.67 of neutral, rejected.

    The estimator would otherwise report a confident β_p from the wrong geometry; the verdict
    makes every such frame invalid and counts it.
    """
    near = scene
    far = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera,
                                                                face_distance_mm=900.0))
    k = near.camera.camera_matrix
    e = head_truth(near, Pose()).iris_px
    cal = Calibration.capture(equalized_luminance(render_head(near, Pose())), e[0], e[1], k)
    proc = FrameProcessor(ProcessorConfig(auto_calibrate=False), calibration=cal)
    results = [proc.process(render_head(far, Pose(yaw_deg=y)), 0.1 * i, k)
               for i, y in enumerate((0.0, 0.0, 5.0, 5.0, 0.0))]
    assert not any(r.valid for r in results)
    found = [r for r in results if r.eyes_found]
    assert found and all('eye_distance' in r.implausible for r in found)
    assert proc.plausibility.counts['eye_distance'] == len(found)


def test_a_pair_shrinking_more_than_its_turn_explains_is_rejected():
    """messi's right-eye track sliding inward on a 20° hold (640x480 skin-coloured wall).

    Measured (gt_cases.OTHER_CAMERAS[2]): 42.2 px between the eyes at neutral, 27.8 px while
    β_p read 31.1°, i.e. 0.77 of what cos β_p leaves; it passed the old bound (0.75) and was
    valid 11.1° off. The lowest ratio of a frame valid on the bench's --quick set is 0.85
    (astro_b's sweep): that one still passes.
    """
    check = Plausibility()
    beta = math.radians(31.1)
    slid = Estimate(0.0, np.array([343.1, 267.7]), np.array([370.9, 263.6]), beta, 0.0, 0.0,
                    None)
    assert 'eye_distance' in check.verdict(slid, 42.2)
    right = np.array([300.0, 260.0])
    kept = Estimate(1.0, right, right + (0.85 * 42.2 * math.cos(beta), 0.0), beta, 0.0, 0.0, None)
    assert 'eye_distance' not in check.verdict(kept, 42.2)


def test_no_frame_valid_more_than_10_degrees_off_while_the_track_slides(tmp_path):
    """The whole sequence through headchair_estimate (before: 4 frames, up to 11.2° off)."""
    cv2.setNumThreads(1)
    scene = HeadScene(RenderConfig(seed=100 + 7, **OTHER_CAMERAS[2][1]), face='messi')
    score = evaluate_case(GTCase('messi/mixed_short', scene, 'mixed_short', 10.0), tmp_path)
    assert score.wrong_total == 0, f'{score.wrong_total} frames valid more than 10° off'


def test_a_nod_the_eye_track_does_not_follow_is_not_reported(tmp_path):
    """A nod the eyes did not follow: the flow saw it, so the frames are refused.

    The 320x240 wide angle, astro_b in glasses, the demo drive: as the head nods 15° to go, the
    eyebrows move into the eye track's place and the pair reads α 0-2° (before: 17 frames of
    the first nod valid, 13-15° off).
    """
    cv2.setNumThreads(1)
    scene = HeadScene(RenderConfig(seed=315, **OTHER_CAMERAS[1][1]), face='astro_b')
    case = GTCase('astro_b/driving', scene, 'driving', 10.0)
    frames, truth_csv = written_case(case, tmp_path)
    run_estimator(case, frames, tmp_path / 'estimate.csv')
    truth, est = read_csv(truth_csv), read_csv(tmp_path / 'estimate.csv')
    first_nod = np.arange(len(truth['frame'])) < 65
    off = np.abs(est['alpha_deg'] - truth['pitch_deg'])[first_nod]
    assert np.nansum(truth['pitch_deg'][first_nod] >= 15.0) >= 15      # the nod is held
    assert not np.any(off > 10.0), f'{int(np.sum(off > 10.0))} frames valid more than 10° off'
