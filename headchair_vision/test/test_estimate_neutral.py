"""headchair_estimate --neutral: the protocol neutral on a head that moves right after frame 0."""
from __future__ import annotations

import csv
import dataclasses
import re

import cv2
import numpy as np

from headchair_vision.core.calibration import Calibration
from headchair_vision.core.gt_cases import (CAMERAS, OTHER_CAMERAS, GTCase, geometry_cases,
                                            occlusion_and_exit)
from headchair_vision.core.gt_eval import evaluate_case
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.offline_calibration import _Scan
from headchair_vision.core.render import RenderConfig, eyes_in_frame, render_frame
from headchair_vision.core.sequences import Keyframe, sample
from headchair_vision.estimate import main

# Straight ahead for one frame, a sweep to ±20° at once, then a long still hold at 15°: the
# stillest stretch (what the old rule took as neutral) is the hold, 15° off.
SCRIPT = [Keyframe(0.0, 0.0, 0.1, ramp_s=0.0), Keyframe(20.0, 0.0, 0.0, ramp_s=1.0),
          Keyframe(-20.0, 0.0, 0.0, ramp_s=1.5), Keyframe(15.0, 0.0, 1.5, ramp_s=0.8)]
FPS = 10.0


def _betas(path) -> np.ndarray:
    return np.array([float(r['beta_p_deg']) for r in csv.DictReader(open(path))])


def test_neutral_first_frame_file_and_auto(tmp_path, capsys) -> None:
    """first: frame 0 and at most the next two (the head moves from frame 1).

    β_p within 1° MAE and 3° max; the frame index gives the same neutral; a saved calibration
    reproduces the CSV; auto is 15° off.
    """
    cfg = RenderConfig()
    poses = sample(SCRIPT, FPS)
    frames = tmp_path / 'frames'
    frames.mkdir()
    for fp in poses:
        cv2.imwrite(str(frames / f'{fp.frame:04d}.png'), render_frame(cfg, fp.pose, fp.frame))
    truth = np.array([fp.pose.yaw_deg for fp in poses])
    visible = np.array([eyes_in_frame(cfg, fp.pose) for fp in poses])
    common = [str(frames), '--fps', str(FPS), '--focal-px', '300', '--quiet']

    assert main(common + ['--csv', str(tmp_path / 'first.csv'),
                          '--save-calibration', str(tmp_path / 'cal.npz')]) == 0
    log = capsys.readouterr().err
    # frames 1-2 are still within 0.5° (the ramp eases out of frame 0): at most those join
    assert re.search(r'neutral \(first\): frames? 0(-[12] \([23] averaged\))?,', log), log
    first = _betas(tmp_path / 'first.csv')
    err = np.abs(first - truth)[visible & np.isfinite(first)]
    assert err.size >= 0.95 * visible.sum()
    assert err.mean() <= 1.0 and err.max() <= 3.0, (err.mean(), err.max())

    assert main(common + ['--csv', str(tmp_path / 'f0.csv'), '--neutral', '0']) == 0
    assert 'neutral (frame): frame 0,' in capsys.readouterr().err
    np.testing.assert_allclose(_betas(tmp_path / 'f0.csv'), first, atol=0.6, equal_nan=True)

    assert main(common + ['--csv', str(tmp_path / 'file.csv'),
                          '--neutral', str(tmp_path / 'cal.npz')]) == 0
    np.testing.assert_array_equal(_betas(tmp_path / 'file.csv'), first)

    assert main(common + ['--csv', str(tmp_path / 'auto.csv'), '--neutral', 'auto',
                          '--geometry', 'assumed']) == 0
    auto = _betas(tmp_path / 'auto.csv')
    hold = np.array([fp.settled and fp.pose.yaw_deg == 15.0 for fp in poses])
    assert np.nanmedian(np.abs(auto[hold] - 15.0)) > 10.0      # it took the hold as neutral


def test_a_neutral_found_long_after_the_face_is_refused(tmp_path, capsys) -> None:
    """Eyes found only on a head already turned 10°, off the face's axis: no neutral at all.

    messi_b (glasses, heavy brows) in front of a skin-coloured wall: the generic template finds
    no eyes while the user looks straight ahead, and the first pair comes 2.4 s in, on the 10°
    hold. That pair is not either side of the face's centre line (it was taken as a neutral
    before, with every estimate valid and about 10° off; then refused only for its lateness),
    so no neutral is taken, and widening --neutral-within does not take it either. The
    lateness rule itself: a neutral 2.4 s after the face is doubtful under 1.5 s, not under 5.
    """
    # the start of messi_b/occlusion_exit in bench/accuracy_multiface.py --quick (its seed)
    scene = HeadScene(RenderConfig(seed=2, **CAMERAS[2][1]), face='messi_b')
    script = occlusion_and_exit()[:3]        # neutral 1.5 s, a turn to 10°, a board coming in
    frames = tmp_path / 'frames'
    frames.mkdir()
    for fp in sample(script, FPS):
        img, _ = render_head_with_truth(scene, fp.pose, fp.frame)
        cv2.imwrite(str(frames / f'{fp.frame:04d}.png'), img)
    common = [str(frames), '--fps', str(FPS), '--focal-px', str(CAMERAS[2][1]['focal_px']),
              '--quiet']
    for extra in ([], ['--neutral-within', '5']):
        assert main(common + ['--csv', str(tmp_path / 'late.csv'), *extra]) == 0
        log = capsys.readouterr().err
        assert re.search(r'both eyes measured on \d+ frame\(s\), never either side of the '
                         r"face's centre line", log), log
        assert np.isnan(_betas(tmp_path / 'late.csv')).all()
    tmpl = np.full((11, 15), 128, np.uint8)
    late = _Scan(Calibration(np.array([100.0, 90.0]), np.array([140.0, 90.0]), np.eye(3), tmpl,
                             tmpl, stamps=(12.4, 12.5, 12.6, 12.7, 12.8)), {}, 10.0)
    assert late.doubtful(1.5) == 'both eyes first found 2.4 s after the face, later than 1.5 s'
    assert late.doubtful(5.0) is None


def test_a_neutral_found_on_a_turning_head_is_looked_for_again(tmp_path, capsys) -> None:
    """Eyes first found 1.2 s in, on one frame of a turn: never taken as the neutral.

    messi_b (glasses, painted brows) with a 58 mm IPD, `geometry_short`: the generic template
    finds its eyes only on a 5° frame of the first turn, and they move on the next frame.
    Taken as the neutral (as before), every estimate was 5.7° off and 10 frames were valid
    more than 10° off. The input is scanned again with the user's own templates. Since the
    brow check also looks beside straight below (2026-12-25), they find the eyes on the face's
    first frame, where the head is straight ahead: that is the neutral (before, they found
    nothing there and nothing was estimated).
    """
    case = next(c for c in geometry_cases('messi_b', 'geometry_short', FPS) if 'IPD 58' in c.name)
    frames = tmp_path / 'frames'
    frames.mkdir()
    truth = []
    for fp in case.poses():
        img, _ = render_head_with_truth(case.scene, fp.pose, fp.frame)
        cv2.imwrite(str(frames / f'{fp.frame:04d}.png'), img)
        truth.append(fp.pose.yaw_deg)
    common = [str(frames), '--fps', str(FPS), '--focal-px', str(CAMERAS[0][1]['focal_px']),
              '--quiet']
    assert main(common + ['--csv', str(tmp_path / 'turn.csv')]) == 0
    log = capsys.readouterr().err
    assert re.search(r'neutral \(first\): frame 0, .*both eyes first found 1\.\d s after the face '
                     r'and not held still for 0\.3 s \(1 frame\(s\)\); found again with the '
                     r"user's own", log), log
    assert truth[0] == 0.0
    err = np.abs(_betas(tmp_path / 'turn.csv') - np.array(truth))
    assert np.isfinite(err).sum() >= 0.9 * len(err)
    assert np.nanmean(err) < 1.0 and np.nanmax(err) < 5.0, (np.nanmean(err), np.nanmax(err))


def test_a_neutral_the_second_pass_finds_late_is_refused(tmp_path):
    """messi_b (glasses) on the noisy 640x480 camera, light steps and 10° holds, at 10 fps.

    The generic template found its eyes 1.2 s in, mid-turn, so the input was scanned again with
    templates cut there. That pass dropped the face as a skin region without eyes until it found
    them, on the 10° hold 2.2 s in, so it counted the neutral as found with the face, on time:
    every estimate was 10-16° off, 36 frames valid > 10°. The face was in view from the first
    frame, so that neutral is late and nothing is estimated.
    """
    cv2.setNumThreads(1)
    scene = HeadScene(RenderConfig(seed=4 * 31, **CAMERAS[3][1]), face='messi_b')
    score = evaluate_case(GTCase('messi_b/lighting', scene, 'lighting', FPS), tmp_path)
    assert score.wrong_total == 0, f'{score.wrong_total} frames valid more than 10° off'


def test_a_neutral_taken_mid_turn_on_the_first_face_frame_is_refused(tmp_path, capsys):
    """messi_b (glasses) on a wide-angle camera no set used: the first face is mid-turn.

    gt_cases.OTHER_CAMERAS[1] (320x240, f 240 px, 550 mm), mixed_short at 10 fps. The template
    found no eyes at neutral, so the pipeline counted no face there either; its first face was
    a 19.7 px pair (28 px between the irises) at 18.7° of the first turn, 1.5 s in, taken as
    the neutral on that one frame: 10 frames valid > 10° off, one 20° off with the sign wrong.
    A neutral not held still must be at the input's start.
    """
    cv2.setNumThreads(1)
    scene = HeadScene(RenderConfig(seed=100 + 4 * 7, **OTHER_CAMERAS[1][1]), face='messi_b')
    score = evaluate_case(GTCase('messi_b/mixed_short', scene, 'mixed_short', FPS), tmp_path)
    log = capsys.readouterr().err
    assert score.wrong_total == 0, f'{score.wrong_total} frames valid more than 10° off'
    assert re.search(r'both eyes first found 1\.\d s into the input and not held still', log), log


def test_a_held_neutral_long_into_an_input_that_starts_with_a_face_is_refused(tmp_path, capsys):
    """A neutral held 5.6 s into an input whose first frame shows a face: nothing estimated.

    messi_b (glasses) on the wide angle, `pitch` at 10 fps: the generic template finds a pair
    20 px above the irises only 5.6 s in, on a 12° nod held 0.7 s, and it was the neutral: 30
    frames valid > 10° off. The face is on the input's first frame (the Haar cascade sees it),
    so a neutral that late is a hold of the motion.
    """
    tmpl = np.full((11, 15), 128, np.uint8)
    cal = Calibration(np.array([100.0, 90.0]), np.array([140.0, 90.0]), np.eye(3), tmpl, tmpl,
                      stamps=(5.6, 5.7, 5.8, 5.9, 6.0, 6.1, 6.2))
    scan = _Scan(cal, {}, 5.6, first_frame=0.0, face_at_start=True)
    assert scan.doubtful(1.5) == ('both eyes first found 5.6 s into the input, later than 1.5 s, '
                                  'though a face was in view on its first frame')
    assert dataclasses.replace(scan, face_at_start=False).doubtful(1.5) is None   # walked in
    cv2.setNumThreads(1)
    scene = HeadScene(RenderConfig(seed=300 + 4 * 7 + 1, **OTHER_CAMERAS[1][1]), face='messi_b')
    score = evaluate_case(GTCase('messi_b/pitch', scene, 'pitch', FPS), tmp_path)
    log = capsys.readouterr().err
    assert score.wrong_total == 0, f'{score.wrong_total} frames valid more than 10° off'
    assert 'though a face was in view on its first frame' in log, log
