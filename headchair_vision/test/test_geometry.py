"""Per-user head geometry from a turn, and the neutral rules (first / recent / auto)."""
from __future__ import annotations

import numpy as np
import pytest

from headchair_vision.core.calibration import Calibration, FirstNeutral, RecentNeutral
from headchair_vision.core.geometry import HeadGeometry, fit_geometry, fit_geometry_or_why
from headchair_vision.core.homography import YawEstimator
from headchair_vision.core.render import Pose, RenderConfig, true_eye_pixels


def _turn(cfg: RenderConfig, amplitude: float = 25.0, n: int = 90) -> np.ndarray:
    yaws = amplitude * np.sin(np.linspace(0.0, 2.0 * np.pi, n))
    return np.array([true_eye_pixels(cfg, Pose(yaw_deg=b, pitch_deg=2.0 * np.sin(b / 7.0)))
                     for b in yaws])


@pytest.mark.parametrize('pivot, ipd', [(80.0, 58.0), (120.0, 68.0), (120.0, 58.0), (80.0, 68.0)])
def test_turn_gives_the_pivot_to_ipd_ratio(pivot: float, ipd: float) -> None:
    """Exact eye pixels of a ±25° turn (head off-axis): the ratio within 0.5 %.

    With 0.3 px noise within 3 %; β_p with it within 0.3° at ±20° (assumed 100 / 63: up to 6.5°
    off).
    """
    cfg = RenderConfig(pivot_behind_mm=pivot, eye_distance_mm=ipd, face_offset_mm=(40.0, -30.0))
    neutral = true_eye_pixels(cfg, Pose())
    eyes = _turn(cfg)
    g = fit_geometry(eyes[:, 0], eyes[:, 1], cfg.camera_matrix, (neutral[0], neutral[1]))
    assert g is not None and g.source == 'turn' and g.eye_distance_mm == 63.0
    assert g.ratio == pytest.approx(pivot / ipd, rel=0.005)
    assert g.turn_deg[0] == pytest.approx(25.0, abs=0.5) and g.residual_px < 0.05
    noisy = eyes + np.random.default_rng(1).normal(0.0, 0.3, eyes.shape)
    gn = fit_geometry(noisy[:, 0], noisy[:, 1], cfg.camera_matrix, (neutral[0], neutral[1]))
    assert gn.ratio == pytest.approx(pivot / ipd, rel=0.03)
    fitted, assumed = YawEstimator(63.0, g.pivot_behind_mm), YawEstimator()
    for est in (fitted, assumed):
        est.calibrate(neutral[0], neutral[1], cfg.camera_matrix)
    for b in (-20.0, 20.0):
        e = true_eye_pixels(cfg, Pose(yaw_deg=b))
        assert abs(np.degrees(fitted.estimate(e[0], e[1]).beta) - b) < 0.3


def test_turn_must_go_both_ways() -> None:
    """A turn to one side only, or too small, does not fix the ratio: None, not a guess."""
    cfg = RenderConfig(pivot_behind_mm=120.0)
    neutral = true_eye_pixels(cfg, Pose())
    one_side = np.array([true_eye_pixels(cfg, Pose(yaw_deg=b)) for b in np.linspace(0, 25, 40)])
    small = _turn(cfg, amplitude=6.0)
    for eyes in (one_side, small):
        assert fit_geometry(eyes[:, 0], eyes[:, 1], cfg.camera_matrix,
                            (neutral[0], neutral[1])) is None
        g, why = fit_geometry_or_why(eyes[:, 0], eyes[:, 1], cfg.camera_matrix,
                                     (neutral[0], neutral[1]))
        assert g is None and '10 deg each way needed' in why, why


def test_a_turn_made_nodded_gives_no_geometry_and_a_nod_beside_a_level_turn_is_harmless(
        ) -> None:
    """Only a turn made with the head level fixes the ratio; a nod elsewhere does not block it.

    The demo drive turns only with the head nodded 15°. On a real track the eye points slide
    under that pitch (messi at 320x240 on the wide angle: 2-4 px inward on 29 px between the
    pupils), and the fit read the slide as foreshortening: ρ 1.14 for 1.67, its 15° turns as
    27-29°, 86 frames valid > 10° off. So a turn counts only within LEVEL_DEG of the neutral
    pitch, even where (as on these exact pixels) the nodded points would fit.
    """
    cfg = RenderConfig(pivot_behind_mm=110.0, eye_distance_mm=66.0)
    neutral = true_eye_pixels(cfg, Pose())
    yaws = 25.0 * np.sin(np.linspace(0.0, 2.0 * np.pi, 90))
    nodded = np.array([true_eye_pixels(cfg, Pose(yaw_deg=b, pitch_deg=15.0)) for b in yaws])
    g, why = fit_geometry_or_why(nodded[:, 0], nodded[:, 1], cfg.camera_matrix, tuple(neutral))
    assert g is None and 'the turn made with the head level' in why, why
    nod = np.array([true_eye_pixels(cfg, Pose(pitch_deg=p)) for p in np.linspace(0, 15, 20)])
    both = np.concatenate([_turn(cfg), nod])
    g, why = fit_geometry_or_why(both[:, 0], both[:, 1], cfg.camera_matrix, tuple(neutral))
    assert g is not None and g.ratio == pytest.approx(110.0 / 66.0, rel=0.005), why


def test_a_refused_fit_says_why_so_the_user_is_not_told_to_turn_further() -> None:
    """Too few frames, or points no head lever explains, are named as such, not as a short turn.

    Both used to be reported as a turn short of 10°, by the calibration service and by
    headchair_estimate: a user then turns further and fails again.
    """
    cfg = RenderConfig(pivot_behind_mm=120.0)
    neutral = true_eye_pixels(cfg, Pose())
    eyes = _turn(cfg)
    g, why = fit_geometry_or_why(eyes[:5, 0], eyes[:5, 1], cfg.camera_matrix, tuple(neutral))
    assert g is None and why == '5 frame(s) with both eyes measured, at least 8 needed'
    far = RenderConfig(pivot_behind_mm=300.0)           # ρ 4.8: beyond any head's reach
    eyes = _turn(far)
    g, why = fit_geometry_or_why(eyes[:, 0], eyes[:, 1], far.camera_matrix,
                                 tuple(true_eye_pixels(far, Pose())))
    assert g is None and why.startswith('no pivot 66-227 mm behind the eyes explains'), why
    g, why = fit_geometry_or_why(*(_turn(cfg)[:, i] for i in (0, 1)), cfg.camera_matrix,
                                 tuple(neutral))
    assert g is not None and why == ''


def test_a_pivot_shorter_than_any_head_is_refused() -> None:
    """ρ below 1.05 (a pivot 66 mm behind the eyes at 63 mm IPD) is no fit, even exact.

    The shortest head of the issue's range is ρ 1.18 (pivot 80 mm, IPD 68 mm). A fitted ρ of
    1.0-1.07 came from eye matches that slid on a pitched head; taken, it made every angle
    1.5 times too large (a 15° nod read 26°), consistently enough to pass every check.
    """
    short = RenderConfig(pivot_behind_mm=63.0)
    eyes = _turn(short)
    g, why = fit_geometry_or_why(eyes[:, 0], eyes[:, 1], short.camera_matrix,
                                 tuple(true_eye_pixels(short, Pose())))
    assert g is None and why.startswith('no pivot 66-227 mm'), why
    shortest = RenderConfig(pivot_behind_mm=80.0, eye_distance_mm=68.0)
    eyes = _turn(shortest)
    g = fit_geometry(eyes[:, 0], eyes[:, 1], shortest.camera_matrix,
                     tuple(true_eye_pixels(shortest, Pose())))
    assert g is not None and g.ratio == pytest.approx(80.0 / 68.0, rel=0.005)


def test_calibration_file_keeps_the_geometry(tmp_path, frontal) -> None:
    """save/load round trip of the neutral, the templates, the stamps and the geometry."""
    cfg, img = frontal
    e = true_eye_pixels(cfg, Pose())
    cal = Calibration.capture(img[..., 1].copy(), e[0], e[1], cfg.camera_matrix)
    g = HeadGeometry(63.0, 121.5, 'turn', 90, (24.0, -23.0), 0.12)
    cal = Calibration(cal.right_eye, cal.left_eye, cal.camera_matrix, cal.right_template,
                      cal.left_template, g, (1.0, 1.5))
    cal.save(tmp_path / 'c.npz')
    back = Calibration.load(tmp_path / 'c.npz')
    assert back.geometry == g and back.stamps == (1.0, 1.5)
    np.testing.assert_array_equal(back.left_template, cal.left_template)


def test_first_neutral_ends_when_the_eyes_move_or_are_lost() -> None:
    """The protocol: frame 0 and the following still frames only; never a later pose."""
    g = np.zeros((8, 8), np.uint8)
    r, l_ = np.array([100.0, 100.0]), np.array([130.0, 100.0])
    moving = FirstNeutral(frames=15, motion_px=0.6, motion_fraction=0.02)
    assert not moving.add(g, r, l_, True, 0.0)
    assert moving.add(g, r + 1.5, l_ + 1.5, True, 0.1)        # started turning at frame 1
    for i in range(30):                                      # a later long still hold
        assert moving.add(g, r + 20, l_ + 20, True, 0.2 + i)
    assert moving._window[0][3] == 0.0 and len(moving._window) == 1
    still = FirstNeutral(frames=15)
    done = [still.add(g, r + 0.1 * (i % 2), l_, True, i) for i in range(20)]
    assert done.index(True) == 14 and len(still._window) == 15
    lost = FirstNeutral(frames=15)
    for i in range(5):
        lost.add(g, r, l_, True, i)
    assert lost.add(g, r, l_, False, 5) and len(lost._window) == 5


def test_first_neutral_of_an_input_that_ends_during_it(frontal) -> None:
    """A recording that stops while the user still looks ahead keeps that neutral (offline)."""
    cfg, img = frontal
    gray = img[..., 1].copy()
    e = true_eye_pixels(cfg, Pose())
    short = FirstNeutral(frames=15)
    assert short.best_calibration(cfg.camera_matrix) is None
    for i in range(4):
        assert not short.add(gray, e[0], e[1], True, 0.1 * i)
    assert short.calibration(cfg.camera_matrix) is None          # the window is still open
    cal = short.best_calibration(cfg.camera_matrix)
    assert cal is not None and len(cal.stamps) == 4
    np.testing.assert_allclose(cal.right_eye, e[0], atol=1e-9)


def test_recent_neutral_averages_back_while_still(frontal) -> None:
    """A calibrate request: the newest frame and the earlier ones within the tolerance."""
    cfg, img = frontal
    gray = img[..., 1].copy()
    e = true_eye_pixels(cfg, Pose())
    rec = RecentNeutral(frames=15)
    for i in range(10):                                      # turning, then 6 still frames
        off = max(0.0, 6.0 - 1.5 * i)
        rec.add(gray, e[0] + off, e[1] + off, True, float(i))
    cal = rec.calibration(cfg.camera_matrix)
    assert cal.stamps[0] >= 3.0 and cal.stamps[-1] == 9.0
    assert np.abs(cal.right_eye - e[0]).max() < 0.2


def test_offline_geometry_is_refitted_on_the_track_its_own_geometry_gives(frontal) -> None:
    """headchair_estimate's refinement: the eye track is measured again under the first fit.

    The track depends on the geometry it was measured with (templates foreshortened for β, the
    verdict on β); here a head whose track under the assumed geometry reads as pivot 90 mm and
    under that fit as the true 80 mm. A second fit that fails keeps the first.
    """
    from headchair_vision.core.offline_calibration import choose_geometry
    from headchair_vision.core.pipeline import ProcessorConfig

    tracks = {}
    for pivot in (90.0, 80.0):
        cfg = RenderConfig(pivot_behind_mm=pivot)
        eyes = _turn(cfg)
        tracks[pivot] = ([(e[0], e[1]) for e in eyes], cfg.camera_matrix)
    cfg, img = frontal
    neutral = true_eye_pixels(cfg, Pose())
    cal = Calibration.capture(img[..., 1].copy(), neutral[0], neutral[1], cfg.camera_matrix)
    seen = []

    def track_of(c: Calibration):
        seen.append(c.geometry.ratio)
        return tracks[90.0] if len(seen) == 1 else tracks[80.0]

    choice = choose_geometry('auto', cal, ProcessorConfig(), track_of, 'template')
    g, note = choice.geometry, choice.note
    assert choice.eye_point == 'template'
    assert seen[0] == pytest.approx(100.0 / 63.0)
    assert seen[1] == pytest.approx(90.0 / 63.0, rel=0.01)
    assert g.source == 'refined' and g.ratio == pytest.approx(80.0 / 63.0, rel=0.01)
    assert 'refined' in note

    small = [(e[0], e[1]) for e in _turn(RenderConfig(pivot_behind_mm=80.0), amplitude=6.0)]

    def second_fails(c: Calibration):      # as many frames, but a turn too small to fit
        seen.append(c.geometry.ratio)
        return tracks[90.0] if len(seen) == 3 else (small, tracks[80.0][1])

    g = choose_geometry('auto', cal, ProcessorConfig(), second_fails, 'template').geometry
    assert g.ratio == pytest.approx(90.0 / 63.0, rel=0.01)

    def loses_frames(c: Calibration):       # the fitted geometry tracks fewer frames: not kept
        seen.append(c.geometry.ratio)
        return tracks[90.0] if len(seen) == 5 else (tracks[80.0][0][:-10], tracks[80.0][1])

    choice = choose_geometry('auto', cal, ProcessorConfig(), loses_frames, 'template')
    g, note = choice.geometry, choice.note
    assert g is None and 'tracked 10 frame(s) fewer' in note

    choice = choose_geometry('auto', cal, ProcessorConfig(),
                             lambda c: (small, tracks[80.0][1]), 'template')
    assert choice.geometry is None
    assert 'not fitted to the input: the turn reached' in choice.note, choice.note
