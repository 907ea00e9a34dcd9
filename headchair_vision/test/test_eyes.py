"""Step 5: min-eigenvalue corners (Eq. 2-3), K-means eye clusters, template correlation."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from headchair_vision.core.calibration import Calibration
from headchair_vision.core.eyes import (EyePair, band_corners, band_equalized, cluster_eyes,
                                        corner_points, cut_patch, eye_band_mask,
                                        match_template, min_eigenvalue, paper_to_opencv,
                                        template_size)
from headchair_vision.core.gt_cases import CAMERAS
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import Pose, RenderConfig, render_frame, true_eye_pixels
from headchair_vision.core.skin import Ellipse, equalized_luminance, skin_face
from headchair_vision.core.tracking import EyeStatus


def test_min_eigenvalue_is_the_papers_sum_of_products():
    """cornerMinEigenVal rescaled equals λ_min of Σ_Q [Ex², ExEy; ExEy, Ey²] (central diff.)."""
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur(rng.integers(0, 255, (40, 40)).astype(np.uint8), (5, 5), 1.5)
    lam = min_eigenvalue(img)
    f = img.astype(np.float64)
    # Sobel 3x3 / 8 = smoothed per-pixel gradient, which is what the conversion assumes
    ex = cv2.Sobel(f, cv2.CV_64F, 1, 0, ksize=3) / 8.0
    ey = cv2.Sobel(f, cv2.CV_64F, 0, 1, ksize=3) / 8.0
    y, x = 20, 17
    win = np.s_[y - 2:y + 3, x - 2:x + 3]
    c = np.array([[np.sum(ex[win] ** 2), np.sum(ex[win] * ey[win])],
                  [np.sum(ex[win] * ey[win]), np.sum(ey[win] ** 2)]])
    assert lam[y, x] == pytest.approx(np.linalg.eigvalsh(c)[0], rel=1e-3)
    assert paper_to_opencv(100.0) == pytest.approx(100.0 * (8 / 5100) ** 2)


def test_corners_fire_on_corners_not_on_edges_or_flat():
    """Threshold 100: a square's corners pass, its straight edges and flat areas do not."""
    img = np.full((60, 60), 40, np.uint8)
    img[20:40, 20:40] = 200
    pts = corner_points(img, np.full(img.shape, 255, np.uint8), 100.0)
    assert len(pts) >= 4
    for x, y in pts:
        assert min(np.hypot(x - cx, y - cy) for cx in (20, 39) for cy in (20, 39)) <= 3
    lam = min_eigenvalue(img)
    assert lam[30, 20] < 100 and lam[5, 5] < 100 and lam[20, 20] > 100


def test_corners_and_clusters_find_the_eyes(frontal):
    """K-means on the eye-band corners yields a candidate pair near the true eyes."""
    cfg, img = frontal
    gray = equalized_luminance(img)
    face, _ = skin_face(img)
    pts = corner_points(gray, eye_band_mask(gray.shape, face))
    assert 10 <= len(pts) <= 400
    pairs, centres = cluster_eyes(pts, face, 10)
    truth = true_eye_pixels(cfg, Pose())
    best = min(np.abs(np.vstack([p.right, p.left]) - truth).max() for p in pairs)
    assert best < 6.0
    assert len(centres) == 10
    assert cluster_eyes(pts[:3], face)[0] == []


def test_band_corners_are_the_corners_of_the_whole_face_box(frontal):
    """Filtering only the eye band's box finds exactly the corners the whole face box gives.

    Faces shifted, tilted, scaled and clipped by every image edge, on a noisy frame at 640x480
    (the band's box is a third of the face box: the point is the speed, not other corners).
    """
    _, img = frontal
    big = cv2.resize(img, (640, 480))
    rng = np.random.default_rng(5)
    gray = equalized_luminance(np.clip(big + rng.normal(0, 6, big.shape), 0, 255)
                               .astype(np.uint8))
    face, _ = skin_face(big)
    checked = 0
    for dx, dy, scale, angle in [(0, 0, 1.0, 0.0), (-300, 0, 1.0, 0.1), (310, 40, 1.2, -0.2),
                                 (0, -230, 0.8, 0.0), (30, 200, 1.1, 0.3), (-40, 10, 0.5, 0.0),
                                 (250, -200, 1.4, 0.15)]:
        e = Ellipse(face.cx + dx, face.cy + dy, face.l1 * scale, face.l2 * scale,
                    face.angle + angle, face.area)
        x0, y0, x1, y1 = e.bbox(gray.shape[1], gray.shape[0])
        whole = corner_points(gray[y0:y1, x0:x1], eye_band_mask(gray.shape, e)[y0:y1, x0:x1])
        whole = whole + np.array([x0, y0], np.float32)
        np.testing.assert_array_equal(band_corners(gray, e), whole)
        checked += len(whole)
    assert checked > 100


def test_template_refines_to_subpixel(frontal):
    """50x36-scaled templates from the frontal frame find a turned head's eyes within 0.5 px."""
    cfg, img = frontal
    gray0 = equalized_luminance(img)
    e0 = true_eye_pixels(cfg, Pose())
    cal = Calibration.capture(gray0, e0[0], e0[1], cfg.camera_matrix)
    assert cal.right_template.shape[::-1] == template_size(31.5) == (25, 19)
    assert template_size(63.0) == (51, 37)               # the paper's 50x36 at a 63 px eye distance
    pose = Pose(yaw_deg=8.0)
    gray = equalized_luminance(render_frame(cfg, pose))
    truth = true_eye_pixels(cfg, pose)
    for tmpl, start, true in zip((cal.right_template, cal.left_template), e0, truth):
        pos, score = match_template(gray, tmpl, start, (8, 4))
        assert score > 0.85
        assert np.hypot(*(pos - true)) < 0.5


def test_template_edge_cases():
    """Windows that leave the image give no match; patches that leave it give None."""
    gray = np.zeros((30, 30), np.uint8)
    big = np.ones((25, 25), np.uint8)
    assert match_template(gray, big, np.array([2.0, 2.0]), (3, 3))[0] is None
    assert cut_patch(gray, np.array([1.0, 1.0]), (9, 7)) is None
    assert EyePair(np.array([0.0, 0.0]), np.array([3.0, 4.0])).distance == 5.0


def test_a_low_contrast_face_still_has_corners_the_papers_threshold_misses():
    """Eyes 5 grey levels darker than the skin still give corners, on both eyes.

    No corner passes the paper's 100; the bar relative to the strongest corner of the region
    finds both blobs.
    """
    img = np.full((60, 80), 60, np.uint8)
    for cx in (25, 55):
        cv2.rectangle(img, (cx - 3, 28), (cx + 3, 32), 55, -1)
    mask = np.full(img.shape, 255, np.uint8)
    assert len(corner_points(img, mask, 100.0, min_points=0)) == 0
    pts = corner_points(img, mask, 100.0)
    assert len(pts) >= 4
    near = [np.min(np.abs(pts[:, 0] - cx)) <= 4 for cx in (25, 55)]
    assert all(near) and np.all(np.abs(pts[:, 1] - 30) <= 4)


@pytest.mark.parametrize('face', ['astronaut', 'messi'])
def test_a_squeezed_neutral_template_stays_on_the_far_eye_of_a_turned_head(face):
    """A squeezed neutral template stays on the far eye of a curved 3D head turned ±20°.

    Foreshortened as a curved head turns (eye_surface_angle_deg 45) it lands on the true iris of
    both eyes within 1.5 px; matched unscaled it slides further on the far eye (a gain error of
    β_p on other faces).
    """
    from headchair_vision.core.eyes import eye_foreshortening, foreshortened
    from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
    from headchair_vision.core.render import RenderConfig
    scene = HeadScene(RenderConfig(width=640, height=480, focal_px=560.0), face=face,
                      glasses=False)
    img, truth = render_head_with_truth(scene, Pose())
    gray = equalized_luminance(img)
    cal = Calibration.capture(gray, truth.iris_px[0], truth.iris_px[1], np.eye(3))
    templates = (cal.right_template, cal.left_template)
    for yaw in (20.0, -20.0):
        img, truth = render_head_with_truth(scene, Pose(yaw_deg=yaw))
        gray = equalized_luminance(img)
        scales = eye_foreshortening(np.radians(yaw), np.radians(45.0))
        assert (scales[0] > 1.0 > scales[1]) == (yaw > 0)     # the far eye is squeezed
        far = 1 if yaw > 0 else 0
        errors = {}
        for label, use in (('squeezed', scales), ('unscaled', (1.0, 1.0))):
            out = []
            for eye in (0, 1):
                pos, score = match_template(gray, foreshortened(templates[eye], use[eye]),
                                            truth.iris_px[eye], (12, 6))
                assert pos is not None and (score > 0.5 or label == 'unscaled')
                out.append(float(np.hypot(*(pos - truth.iris_px[eye]))))
            errors[label] = out
        assert max(errors['squeezed']) <= 1.5, (yaw, errors)
        assert errors['unscaled'][far] > errors['squeezed'][far], (yaw, errors)


def test_foreshortening_of_a_flat_and_a_curved_face():
    """Neutral: unscaled; a flat face: both eyes cos β; a curved one: near wider, far narrower."""
    from headchair_vision.core.eyes import eye_foreshortening, foreshortened
    assert eye_foreshortening(0.0, np.radians(45.0)) == (1.0, 1.0)
    assert eye_foreshortening(np.radians(20.0), 0.0) == pytest.approx((np.cos(0.349066),) * 2)
    assert eye_foreshortening(float('nan'), np.radians(45.0)) == (1.0, 1.0)
    right, left = eye_foreshortening(np.radians(20.0), np.radians(45.0))
    assert right == pytest.approx(np.cos(np.radians(25)) / np.cos(np.radians(45)))
    assert left == pytest.approx(np.cos(np.radians(65)) / np.cos(np.radians(45)))
    t = np.arange(35 * 25, dtype=np.uint8).reshape(25, 35)
    assert foreshortened(t, 1.0) is t
    assert foreshortened(t, 0.6).shape == (25, 21)


def test_face_shape_evidence_needs_turned_frames_and_follows_their_mean():
    from headchair_vision.core.eyes import FaceShapeEvidence
    ev = FaceShapeEvidence()
    assert not ev.curved and not ev.wants(np.radians(3.0)) and ev.wants(np.radians(-6.0))
    ev.add(0.2)
    ev.add(0.1)
    assert not ev.curved                       # two frames are not enough
    ev.add(float('nan'))
    ev.add(-0.05)
    assert ev.curved and ev.frames == 3
    for _ in range(10):
        ev.add(-0.1)
    assert not ev.curved
    for _ in range(ev.decide_frames):
        ev.add(-0.1)
    assert not ev.wants(np.radians(20.0)) and not ev.curved      # decided: one shape per frame
    ev.reset()
    assert not ev.curved and ev.frames == 0 and ev.wants(np.radians(20.0))
    assert FaceShapeEvidence('curved').curved and not FaceShapeEvidence('curved').wants(1.0)
    with pytest.raises(ValueError):
        FaceShapeEvidence('round')


def test_auto_shape_stays_flat_on_a_photo_card_and_turns_curved_on_a_3d_head():
    """eye_shape auto: a photo card stays flat, a turning 3D head becomes curved.

    The card keeps the flat foreshortening (its β_p is what it was); a head turning ±20°
    switches to the curved one within its first turn.
    """
    from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
    from headchair_vision.core.pipeline import FrameProcessor
    from headchair_vision.core.render import RenderConfig
    from headchair_vision.core.sequences import Keyframe, sample
    script = [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0), Keyframe(20.0, 0.0, 0.3, ramp_s=1.0),
              Keyframe(-20.0, 0.0, 0.3, ramp_s=1.5)]
    cfg = RenderConfig()
    card, head = FrameProcessor(), FrameProcessor()
    scene = HeadScene(cfg, face='astronaut')
    switched = None
    for fp in sample(script, 10.0):
        card.process(render_frame(cfg, fp.pose, fp.frame), fp.t, cfg.camera_matrix)
        img, _ = render_head_with_truth(scene, fp.pose)
        head.process(img, fp.t, cfg.camera_matrix)
        if switched is None and head.face_shape == 'curved':
            switched = fp.pose.yaw_deg
        assert card.face_shape == 'flat'
    assert switched is not None and 5.0 <= switched <= 20.0, switched
    assert head.face_shape == 'curved'


def test_the_faces_own_shape_measures_just_under_the_bar_where_the_other_clears_it():
    """A turned frame: the decided shape peaks just under min_correlation, the other above it.

    Where the other shape finds the same eyes (within ``shape_agreement`` eye distances: the two
    widths differ by a few px at 20°, both eyes the same way) the decided shape's pair is the
    measurement; a peak below ``shape_agreement_floor``, another place or neither shape above
    the bar is no measurement (astro_c's glasses: 7 of 48 turned frames were PREDICTED).
    """
    from types import SimpleNamespace
    from headchair_vision.core.eye_measure import EyeMeasurement
    from headchair_vision.core.pipeline import ProcessorConfig
    cfg = ProcessorConfig()
    me = SimpleNamespace(config=cfg)
    bar = cfg.min_correlation

    def pair(x: float, score: float) -> EyePair:
        return EyePair(np.array([x, 100.0]), np.array([x + 58.0, 100.0]), score)

    decided = pair(300.0, bar - 0.02)
    assert EyeMeasurement._agreeing(me, decided, pair(304.0, bar + 0.06), bar) is decided
    assert EyeMeasurement._agreeing(me, decided, pair(309.0, bar + 0.06), bar) is None   # > 0.1
    assert EyeMeasurement._agreeing(me, decided, pair(300.0, bar - 0.01), bar) is None
    low = pair(300.0, cfg.shape_agreement_floor - 0.01)
    assert EyeMeasurement._agreeing(me, low, pair(300.0, 0.9), bar) is None


def test_a_dark_face_on_a_grey_wall_keeps_corners_in_its_eye_band():
    """astro_b (dark skin) at 640x480 in front of the grey wall: eyes found on the first frame.

    The frame's equalization leaves its eye band 15 grey levels: 1 corner there, no pair, and
    the face was dropped. Stretched over the band alone it has its corners back, and the
    pipeline measures both eyes within 0.064 eye distances of the irises.
    """
    cfg = RenderConfig(**CAMERAS[1][1])
    img, truth = render_head_with_truth(HeadScene(cfg, face='astro_b'), Pose())
    res = FrameProcessor().process(img, 0.0, cfg.camera_matrix)
    assert res.face_found
    gray = equalized_luminance(img)
    band = eye_band_mask(gray.shape, res.ellipse)
    assert np.percentile(gray[band > 0], 95) <= 20          # what the frame's equalization left
    assert len(res.corners) < 8 <= 50 <= len(band_corners(gray, res.ellipse, stretched=True))
    assert res.right_status == res.left_status == EyeStatus.MEASURED
    d = float(np.linalg.norm(truth.iris_px[1] - truth.iris_px[0]))
    err = np.abs(np.array([res.right_eye, res.left_eye]) - truth.iris_px).max()
    assert err <= 0.064 * d, err


def test_band_equalization_is_opencvs_over_the_band_pixels_only():
    """Over a whole-ROI band it is cv2.equalizeHist; pixels outside the band do not count."""
    rng = np.random.default_rng(0)
    roi = rng.integers(20, 60, (40, 50)).astype(np.uint8)
    assert np.array_equal(band_equalized(roi, np.ones_like(roi)), cv2.equalizeHist(roi))
    band = np.zeros_like(roi)
    band[10:30, 10:40] = 1
    bright = roi.copy()
    bright[band == 0] = 250                      # a bright wall around the band
    out = band_equalized(bright, band)
    assert out[band > 0].min() == 0 and out[band > 0].max() == 255
