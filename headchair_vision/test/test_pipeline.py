"""Whole pipeline on rendered ground truth: the accuracy and availability targets."""
from __future__ import annotations

import math

import numpy as np
import pytest

from headchair_vision.core.calibration import Calibration, NeutralCollector
from headchair_vision.core.errors import FrameError
from headchair_vision.core.pipeline import (LOCALIZER_HAAR, LOCALIZER_SKIN, FrameProcessor,
                                            ProcessorConfig)
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.tracking import EyeStatus


def per_level(results):
    """{level: (mean abs error, max abs error)} over settled hold frames (paper Figs. 11-12)."""
    levels = {}
    for fp, res in results:
        if fp.settled and res.valid:
            levels.setdefault(round(fp.pose.yaw_deg), []).append(
                abs(np.degrees(res.beta_p) - fp.pose.yaw_deg))
    return {k: (float(np.mean(v)), float(np.max(v))) for k, v in levels.items()}


def test_static_test_accuracy(renders):
    """|β| ≤ 20°, 320x240: β_p MAE ≤ 1°, max ≤ 2° on every frame after calibration."""
    cfg, results = renders.processed('static')
    errs, valid, visible = renders.yaw_errors(cfg, results)
    assert valid >= 0.98 * visible
    assert errs.mean() <= 1.0 and errs.max() <= 2.0
    table = per_level(results)
    assert set(table) == {0, 5, -5, 10, -10, 15, -15, 20, -20}
    assert all(mae <= 1.0 and mx <= 2.0 for mae, mx in table.values())


def test_calibrates_on_the_first_steady_frames(renders):
    """Auto-calibration happens during the initial neutral hold (first second)."""
    _, results = renders.processed('static')
    first = next(fp for fp, res in results if res.calibrated)
    assert first.t < 1.0 and first.pose.yaw_deg == 0.0


def test_accuracy_under_noise_compression_gamma(renders):
    """Sensor noise (σ 6), JPEG (q 60) and gamma 1.3 together keep the targets."""
    rcfg, results = renders.processed('static_quick', noise_sigma=6.0, jpeg_quality=60, gamma=1.3,
                                      background='noisy')
    errs, valid, visible = renders.yaw_errors(rcfg, results)
    assert valid >= 0.98 * visible
    assert errs.mean() <= 1.0 and errs.max() <= 2.0


def test_lighting_gains_with_noise(renders):
    """Gain 0.6-1.4 steps with noise: an estimate on ≥ 98 % of face-visible frames, on target."""
    cfg, results = renders.processed('lighting', noise_sigma=5.0)
    errs, valid, visible = renders.yaw_errors(cfg, results)
    assert valid >= 0.98 * visible
    assert errs.mean() <= 1.0 and errs.max() <= 2.0
    gains = {round(fp.pose.gain, 1) for fp, res in results if res.valid}
    assert {0.6, 1.4} <= gains


def test_driving_script(renders):
    """The demo sequence: pitch ±15°, yaw holds, a light drop, face loss; never stale."""
    cfg, results = renders.processed('driving')
    errs, valid, visible = renders.yaw_errors(cfg, results)
    assert valid >= 0.98 * visible and errs.max() <= 2.0
    assert not any(res.valid for fp, res in results if not fp.pose.face_visible)


def test_no_estimate_without_a_face(renders):
    """Face out of frame: no face, no eyes, no β_p, on every such frame; back again afterwards."""
    cfg, results = renders.processed('face_loss')
    gone = [res for fp, res in results if not fp.pose.face_visible]
    assert gone and not any(r.face_found or r.eyes_found or r.valid for r in gone)
    errs, valid, visible = renders.yaw_errors(cfg, results)
    assert valid >= 0.95 * visible and errs.max() <= 2.0


def test_haar_fallback_on_skin_coloured_background(renders):
    """Skin-coloured wall: the skin region is implausible, Haar runs and accuracy holds."""
    cfg, results = renders.processed('static_quick', background='skin')
    assert {res.localizer for _, res in results if res.face_found} == {LOCALIZER_HAAR}
    errs, valid, visible = renders.yaw_errors(cfg, results)
    assert valid >= 0.98 * visible
    assert errs.mean() <= 1.0 and errs.max() <= 2.0
    _, plain = renders.processed('face_loss')
    assert {res.localizer for _, res in plain if res.face_found} == {LOCALIZER_SKIN}


def test_closed_eyes_never_give_a_wrong_estimate(renders):
    """Painted-shut eyes: the face is still found; β_p is either within 2° or not reported."""
    cfg, results = renders.processed('closed_eyes')
    shut = [(fp, res) for fp, res in results if fp.pose.eyes_closed]
    assert all(res.face_found for _, res in shut)
    for fp, res in shut:
        if res.valid:
            assert abs(np.degrees(res.beta_p) - fp.pose.yaw_deg) <= 2.0
    reopened = [res for fp, res in results if not fp.pose.eyes_closed and fp.t > 1.0]
    assert not reopened                                     # (the sequence ends with eyes shut)


def test_explicit_calibration_and_refusal(renders):
    """calibrate_now() refuses without a face and works on a frontal frame."""
    cfg, frames = renders.rendered('face_loss')
    proc = FrameProcessor(ProcessorConfig(auto_calibrate=False))
    with pytest.raises(FrameError, match='no frame'):
        proc.calibrate_now()
    for fp, img in frames[:5]:
        res = proc.process(img, fp.t, cfg.camera_matrix)
    assert not res.calibrated and np.isnan(res.beta_p)
    cal = proc.calibrate_now()
    assert isinstance(cal, Calibration) and cal.eye_distance_px == pytest.approx(31.5, abs=1.0)
    empty = next(img for fp, img in frames if not fp.pose.face_visible)
    proc.process(empty, 9.0, cfg.camera_matrix)
    with pytest.raises(FrameError, match='no face'):
        proc.calibrate_now()


def test_calibration_round_trip(tmp_path, renders):
    """A saved calibration loads back and gives the same β_p on a fresh processor."""
    cfg, results = renders.processed('face_loss')
    cfg, frames = renders.rendered('face_loss')
    proc = FrameProcessor()
    for fp, img in frames[:20]:
        proc.process(img, fp.t, cfg.camera_matrix)
    proc.calibration.save(tmp_path / 'cal.npz')
    again = FrameProcessor(calibration=Calibration.load(tmp_path / 'cal.npz'))
    # a fresh track is confirmed by confirm_frames (2) plausible frames before it is reported
    out = [again.process(img, fp.t, cfg.camera_matrix) for fp, img in frames[24:26]]
    assert not out[0].valid and out[1].valid


def test_a_face_that_comes_back_proves_itself_again(renders):
    """After the face left the frame, its first frame back is not reported (confirm_frames).

    Measured on the 3D heads: a head re-entering from the side read 38 deg on its first frame
    back, reported valid because the count of plausible frames survived the loss.
    """
    cfg, frames = renders.rendered('face_loss')
    proc = FrameProcessor()
    gone = [i for i, (fp, _) in enumerate(frames) if not fp.pose.face_visible]
    back = next(i for i in range(gone[0], len(frames)) if frames[i][0].pose.face_visible)
    out = [proc.process(img, fp.t, cfg.camera_matrix) for fp, img in frames[:back + 2]]
    assert out[gone[0] - 1].valid, 'valid before the face left'
    assert not any(r.face_found for r in out[gone[0] + 2:back])
    assert not out[back].valid and out[back + 1].valid
    # ... but it keeps the estimate it held, for headchair_estimate's offline look-ahead
    held_beta = out[back].pending[0]
    assert abs(np.degrees(held_beta - out[back + 1].beta_p)) < 2.0


def test_a_track_dropped_by_the_flow_check_proves_itself_again(renders):
    """After the optical flow disagreed with the eyes, the re-acquired pair waits its turn.

    The disagreement re-acquires the eyes as a failed verdict does, so the next pair is a fresh
    track and must pass ``confirm_frames`` frames first. The count of plausible frames used to
    survive it: under a key light a pair re-found 7-9 px low, on the shading under the eyes, was
    reported on its first frame (α 16° for 4°), the frame the flow restarted from it.
    """
    cfg, frames = renders.rendered('face_loss')
    proc = FrameProcessor()
    out = [proc.process(img, fp.t, cfg.camera_matrix) for fp, img in frames[:20]]
    assert out[-1].valid and out[-2].valid
    assert proc.check_flow(out[-1], out[-1].beta_p + math.radians(30.0), True) == ('beta',)
    assert not out[-1].valid
    again = [proc.process(img, fp.t, cfg.camera_matrix) for fp, img in frames[20:22]]
    assert not again[0].valid and again[0].pending is not None
    assert again[1].valid


def test_neutral_collector_needs_steady_measured_frames():
    """Moving or predicted eyes restart the steady window."""
    c = NeutralCollector(frames=3, motion_px=0.5)
    g = np.zeros((10, 10), np.uint8)
    r, l_ = np.array([1.0, 1.0]), np.array([5.0, 1.0])
    assert not c.add(g, r, l_, True) and not c.add(g, r + 2, l_, True)
    assert not c.add(g, r, l_, False)
    assert not c.add(g, r, l_, True) and not c.add(g, r, l_, True)
    assert c.add(g, r, l_, True)


def test_eye_status_reported(renders):
    """Measured eyes most of the time on a clean sequence; timings cover every stage."""
    _, results = renders.processed('static')
    st = [res.right_status for _, res in results]
    assert st.count(EyeStatus.MEASURED) >= 0.95 * len(st)
    stages = {'equalize', 'localize', 'corners', 'correlation', 'total'}
    assert stages <= set(results[50][1].timings)


def test_rejects_non_bgr(renders):
    with pytest.raises(FrameError):
        FrameProcessor().process(np.zeros((240, 320), np.uint8), 0.0, RenderConfig().camera_matrix)


def test_neutral_collector_scales_with_face_and_keeps_stillest_window(frontal):
    """2 % of the eye distance is steady for a big face; a jittery start still yields a fallback."""
    cfg, img = frontal
    gray = img[..., 1].copy()
    c = NeutralCollector(frames=4, motion_px=0.6, motion_fraction=0.02)
    r, l_ = np.array([100.0, 120.0]), np.array([200.0, 120.0])       # 100 px apart: 2 px allowed
    wiggle = [0.0, 1.2, -1.2, 0.8]
    assert [c.add(gray, r + w, l_, True) for w in wiggle][-1]
    jittery = NeutralCollector(frames=4, motion_px=0.6, motion_fraction=0.0)
    e = RenderConfig().camera_matrix
    for w in wiggle * 2:
        assert not jittery.add(gray, r + w, l_, True)
    assert jittery.calibration(e) is not None and jittery.best_calibration(e) is not None
    assert NeutralCollector().best_calibration(e) is None


def test_the_users_own_templates_find_eyes_the_generic_one_does_not():
    """messi_b (glasses, heavy brows) at 640x480: the user's own templates find both eyes.

    The generic template finds no eye pair there; the user's own templates (what
    headchair_estimate cuts on a late frame to look again from the start) find both eyes within
    1 px, and keep them after the face was lost.
    """
    from headchair_vision.core.gt_cases import CAMERAS
    from headchair_vision.core.head_scene import HeadScene, head_truth, render_head
    from headchair_vision.core.render import Pose
    from headchair_vision.core.skin import equalized_luminance

    scene = HeadScene(RenderConfig(**CAMERAS[1][1]), face='messi_b')
    k = scene.camera.camera_matrix
    e = head_truth(scene, Pose()).iris_px
    own = Calibration.capture(equalized_luminance(render_head(scene, Pose())), e[0], e[1], k)
    frame = render_head(scene, Pose(yaw_deg=3.0), 5)
    truth = head_truth(scene, Pose(yaw_deg=3.0)).iris_px
    generic = FrameProcessor(ProcessorConfig(auto_calibrate=False))
    assert not generic.process(frame, 0.0, k).eyes_found
    seeded = FrameProcessor(ProcessorConfig(auto_calibrate=False))
    seeded.seed_templates((own.right_template, own.left_template), own.eye_distance_px)
    empty = np.full_like(frame, 90)
    for t, img in enumerate((frame, empty, frame)):          # found, face lost, found again
        res = seeded.process(img, 0.1 * t, k)
        if img is empty:
            assert not res.face_found
            continue
        assert res.eyes_found
        assert np.abs(np.array([res.right_eye, res.left_eye]) - truth).max() <= 1.0


def test_a_neutral_pair_off_to_one_side_of_the_face_is_no_neutral():
    """No calibration, on request or offline, from a pair that is not either side of the face.

    messi_b at 640x480 (the bench's driving case): the pair found is the right eye's outer
    glasses rim and the nose bridge; taken as the neutral it made every angle 1.6 times too
    large. The astronaut in the same camera calibrates.
    """
    from headchair_vision.core.eyes import straddles_face_axis
    from headchair_vision.core.gt_cases import full_set_case, render_case
    from headchair_vision.core.skin import Ellipse
    face = Ellipse(100.0, 100.0, 160.0, 120.0, 0.0)
    assert straddles_face_axis(np.array([75.0, 90.0]), np.array([125.0, 90.0]), face)
    assert not straddles_face_axis(np.array([60.0, 90.0]), np.array([98.0, 90.0]), face)
    for name, calibrates in (('messi_b', False), ('astronaut', True)):
        case = full_set_case(name, 'driving')
        k = case.scene.camera.camera_matrix
        offline = FrameProcessor(ProcessorConfig())                 # the --neutral first rule
        live = FrameProcessor(ProcessorConfig(auto_calibrate=False))
        for i, (fp, img, _) in enumerate(render_case(case)):
            res = offline.process(img, fp.t, k)
            live.process(img, fp.t, k)
            if i == 20:
                break
        assert res.eyes_found and res.right_status == res.left_status == EyeStatus.MEASURED
        assert (offline.calibration is not None) == calibrates, name
        if calibrates:
            assert live.calibrate_now() is not None
        else:
            with pytest.raises(FrameError, match="not either side of the face's centre line"):
                live.calibrate_now()
