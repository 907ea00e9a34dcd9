"""The iris centre inside a matched eye, and the offline choice of the eye point β_p uses."""
from __future__ import annotations

from typing import Tuple

import numpy as np
import pytest

from headchair_vision.core.calibration import Calibration
from headchair_vision.core.eyes import cut_patch, template_size
from headchair_vision.core.geometry import HeadGeometry, fit_geometry
from headchair_vision.core.gt_cases import CAMERAS, geometry_cases, render_case
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.homography import YawEstimator
from headchair_vision.core.iris import iris_centre, neutral_irises, template_iris_offset
from headchair_vision.core.offline_calibration import better_eye_point, choose_geometry
from headchair_vision.core.pipeline import FrameProcessor, ProcessorConfig
from headchair_vision.core.render import Pose, RenderConfig, true_eye_pixels
from headchair_vision.core.skin import equalized_luminance
from headchair_vision.core.tracking import EyeStatus

CAM = RenderConfig(**CAMERAS[0][1])          # 320x240, f 300 px, 600 mm, off-axis, cluttered
OFF = np.array([1.5, -1.0])                  # a template match 1.8 px off the iris


@pytest.mark.parametrize('name', ['astronaut', 'astro_b', 'astro_c'])
def test_the_iris_centre_stays_on_the_iris_as_the_head_turns(name):
    """From a match 1.8 px off, each iris within 1.1 px and 0.5 px on average.

    Neutral and turned ±10° / ±20°; three faces on the curved 3D head (astro_b: dark skin and
    deep eyes, its worst 1.03 px; astro_c: glasses), 320x240, eye distance 29 px.
    """
    scene = HeadScene(CAM, face=name)
    errors = []
    for yaw in (0.0, 10.0, 20.0, -10.0, -20.0):
        img, truth = render_head_with_truth(scene, Pose(yaw_deg=yaw))
        gray = equalized_luminance(img)
        distance = float(np.linalg.norm(truth.iris_px[1] - truth.iris_px[0]))
        for xy in truth.iris_px:
            found = iris_centre(gray, xy + OFF, distance)
            assert found is not None, (name, yaw, xy)
            errors.append(float(np.hypot(*(found - xy))))
    assert max(errors) <= 1.1 and np.mean(errors) <= 0.5, (name, np.round(errors, 2))


def test_no_iris_in_a_uniform_window_or_off_the_image():
    gray = np.full((60, 80), 128, np.uint8)
    assert iris_centre(gray, np.array([40.0, 30.0]), 30.0) is None
    ys, xs = np.mgrid[0:60, 0:80]
    r = np.hypot(xs - 40.0, ys - 30.0)
    gray[r <= 3.0] = (20 + 20 * r[r <= 3.0]).astype(np.uint8)     # darkest at its centre
    assert iris_centre(gray, np.array([2.0, 30.0]), 30.0) is None
    found = iris_centre(gray, np.array([41.0, 29.0]), 30.0)
    assert found == pytest.approx([40.0, 30.0], abs=1e-6)


def test_a_template_shows_where_its_iris_is():
    """A neutral template cut 1.8 px off the iris: the offset back to it, within 0.5 px.

    That is how a saved or recorded calibration gives the neutral irises without a new field.
    """
    scene = HeadScene(CAM, face='astronaut')
    img, truth = render_head_with_truth(scene, Pose())
    gray = equalized_luminance(img)
    distance = float(np.linalg.norm(truth.iris_px[1] - truth.iris_px[0]))
    for xy in truth.iris_px:
        tmpl = cut_patch(gray, xy + OFF, template_size(distance))
        assert template_iris_offset(tmpl, distance) == pytest.approx(-OFF, abs=0.5)


def _turn(cfg: RenderConfig, n: int = 60, amplitude: float = 22.0) -> np.ndarray:
    return np.array([true_eye_pixels(cfg, Pose(yaw_deg=b))
                     for b in amplitude * np.sin(np.linspace(0.0, 2.0 * np.pi, n))])


def _choice(template_pts: np.ndarray, iris_pts: np.ndarray, cfg: RenderConfig,
            config: ProcessorConfig = ProcessorConfig()):
    cal = _calibration(cfg)
    track = [(t[0], t[1], (i[0], i[1])) for t, i in zip(template_pts, iris_pts)]
    return choose_geometry('auto', cal, config, lambda c: (track, cfg.camera_matrix))


def _calibration(cfg: RenderConfig) -> Calibration:
    """A neutral whose templates show a dark disc right at their centres (iris offset 0)."""
    neutral = true_eye_pixels(cfg, Pose())
    w, h = template_size(float(np.hypot(*(neutral[1] - neutral[0]))))
    ys, xs = np.mgrid[0:h, 0:w]
    r = np.hypot(xs - (w - 1) / 2, ys - (h - 1) / 2)
    tmpl = np.where(r <= 3.0, 30 + 20 * r, 150).astype(np.uint8)
    cal = Calibration(neutral[0], neutral[1], cfg.camera_matrix, tmpl, tmpl.copy())
    irises = neutral_irises(cal.right_eye, cal.left_eye, (cal.right_template, cal.left_template),
                            cal.eye_distance_px)
    assert np.array(irises) == pytest.approx(neutral, abs=1e-6)
    return cal


def test_auto_keeps_the_points_the_head_model_explains_better():
    """Auto fits both point sets and keeps the one the rigid model fits better.

    Pivot 80 mm. Matches that foreshorten 0.3 px too much at 20° (as measured on the 3D heads)
    against exact irises: the irises are chosen and give the true ratio, where the matches'
    fit is 10 % low. Irises that jitter 0.8 px (lashes, not an iris): the matches.
    """
    cfg = RenderConfig(pivot_behind_mm=80.0)
    exact = _turn(cfg)
    ipd = exact[:, 1, 0] - exact[:, 0, 0]
    squeeze = 0.3 * (1.0 - ipd / ipd.max()) / (1.0 - np.cos(np.radians(20.0)))
    matches = exact.copy()
    matches[:, 0, 0] += squeeze / 2.0
    matches[:, 1, 0] -= squeeze / 2.0
    choice = _choice(matches, exact, cfg)
    assert choice.eye_point == 'iris' and 'eye point iris' in choice.note
    assert choice.geometry.ratio == pytest.approx(80.0 / 63.0, rel=0.01)
    template_only = choose_geometry('auto', _calibration(cfg), ProcessorConfig(),
                                    lambda c: ([(m[0], m[1]) for m in matches],
                                               cfg.camera_matrix), 'template')
    assert template_only.eye_point == 'template'
    assert template_only.geometry.ratio < 0.95 * 80.0 / 63.0
    jitter = exact + np.random.default_rng(3).normal(0.0, 0.8, exact.shape)
    choice = _choice(matches, jitter, cfg)
    assert choice.eye_point == 'template'
    assert choice.geometry.ratio == pytest.approx(template_only.geometry.ratio)


def test_the_irises_are_fitted_only_where_the_matches_gave_a_geometry():
    """A turn too small for the matches gives no geometry from the irises inside them either.

    Matches of a ±8° turn (refused: 10° each way needed) with irises that drift as a ±14° turn
    about a 70 mm pivot would, fitted alone, give ρ 1.11 and a turn that passes the check only
    because that small ρ makes it large (messi's pitch holds: ρ 1.23 from lashes, then 101
    frames valid and more than 10° off). The assumed geometry stays, on the matches.
    """
    cfg = RenderConfig()
    small = _turn(cfg, amplitude=8.0)
    drifting = _turn(RenderConfig(pivot_behind_mm=70.0), amplitude=14.0)
    alone = fit_geometry(drifting[:, 0], drifting[:, 1], cfg.camera_matrix,
                         tuple(true_eye_pixels(cfg, Pose())))
    assert alone is not None and alone.ratio < 1.2           # what the irises alone would give
    choice = _choice(small, drifting, cfg)
    assert choice.geometry is None and choice.eye_point == 'template', choice.note
    assert 'the irises are fitted only where the matches gave a fit' in choice.note
    assert '10 deg each way needed' in choice.note
    configured = _choice(small, drifting, cfg, ProcessorConfig(eye_point='iris'))
    assert configured.geometry is None and configured.eye_point == 'iris', configured.note


def _turn_errors(eye_point: str, case) -> Tuple[float, np.ndarray]:
    """ρ fitted to a rendered turn as the live calibration turn does, and β_p's |error| (deg).

    The error is taken on every measured frame of the same turn, under the fitted geometry.
    """
    proc = FrameProcessor(ProcessorConfig(eye_point=eye_point))
    k = case.scene.camera.camera_matrix
    points, yaws = [], []
    for i, (fp, img, _) in enumerate(render_case(case)):
        res = proc.process(img, fp.t, k)
        if i == 5:
            proc.calibrate_now()
        if res.valid and res.right_status == res.left_status == EyeStatus.MEASURED:
            points.append(res.yaw_points)
            yaws.append(fp.pose.yaw_deg)
    pts = np.array(points)
    neutral = proc.neutral_points
    g = fit_geometry(pts[:, 0], pts[:, 1], k, neutral)
    assert g is not None and len(pts) > 40
    est = YawEstimator(g.eye_distance_mm, g.pivot_behind_mm)
    est.calibrate(neutral[0], neutral[1], k)
    beta = np.array([np.degrees(est.estimate(r, le).beta) for r, le in pts])
    return g.ratio, np.abs(beta - np.array(yaws))


def test_the_iris_points_make_the_calibration_turn_read_turns_right():
    """Astronaut on the 3D head, pivot 80 mm, 10 fps turns to ±20°, vision as live.

    After the calibration turn's fit, β_p over the same turn. Measured: the template matches
    fit ρ 1.14 (true 1.27) and read MAE 1.08°, max 2.73°; the irises ρ 1.20, MAE 0.46°, max
    1.10°.
    """
    case = geometry_cases('astronaut', 'geometry_short', 10.0)[0]
    assert '80 mm' in case.name
    truth = 80.0 / 63.0
    rho_m, matches = _turn_errors('template', case)
    rho_i, irises = _turn_errors('iris', case)
    assert irises.mean() <= 0.6 and irises.max() <= 1.5, (irises.mean(), irises.max())
    assert matches.mean() >= 1.5 * irises.mean(), (matches.mean(), irises.mean())
    assert abs(rho_i - truth) < abs(rho_m - truth), (rho_i, rho_m)


def test_fits_that_explain_the_track_alike_keep_the_likelier_head():
    """Residuals within 10 % of each other: the ratio nearer the assumed head's is kept.

    messi_b behind its glasses: irises 0.54 px / ρ 1.23, matches 0.55 px / ρ 1.45 (true 1.59);
    the irises, kept for 0.01 px, read a 20° hold as 24.7° (β_p max 9.7°), the matches 3.2°.
    A clear difference still decides by the residual, wherever the ratio lies.
    """
    prior = ProcessorConfig().pivot_behind_mm / ProcessorConfig().eye_distance_mm

    def fit(pivot: float, residual: float) -> HeadGeometry:
        return HeadGeometry(63.0, pivot, 'refined', 80, (20.0, -20.0), residual)

    assert better_eye_point(fit(77.3, 0.54), fit(91.2, 0.55), prior) == 'template'
    assert better_eye_point(fit(96.4, 0.34), fit(92.3, 0.36), prior) == 'iris'
    assert better_eye_point(fit(80.0, 0.09), fit(75.0, 0.14), prior) == 'iris'     # pivot 80 mm
    assert better_eye_point(fit(73.1, 1.29), fit(128.0, 0.55), prior) == 'template'
