"""The 3D-head ground truth: iris registration, a real solid (not a card), REP 103 signs, faces."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from headchair_vision.core.faces import FACES, PHOTOS, face, face_texture
from headchair_vision.core.gt_cases import GTCase, SCRIPTS, render_case
from headchair_vision.core.head3d import cast, depth_maps, placement
from headchair_vision.core.head_scene import (HeadScene, head_truth, render_head,
                                              render_head_with_truth)
from headchair_vision.core.render import Pose, RenderConfig

CAM640 = RenderConfig(width=640, height=480, focal_px=600.0, face_distance_mm=600.0,
                      face_offset_mm=(30.0, -20.0), background='plain')


def _dark_blob(gray: np.ndarray, xy: np.ndarray, reach: int) -> np.ndarray:
    """Centroid of the darkest 12 % of a (2 reach + 1)² window around ``xy``."""
    x, y = int(round(xy[0])), int(round(xy[1]))
    win = gray[y - reach:y + reach + 1, x - reach:x + reach + 1].astype(np.float64)
    ys, xs = np.nonzero(win <= np.percentile(win, 12))
    return np.array([x - reach + xs.mean(), y - reach + ys.mean()])


# Not messi / messi_b: that photo's labels are the middles of its sideways-looking eyes, 5.6 and
# 3.3 px off their dark blobs here (docs/accuracy.md, Faces).
@pytest.mark.parametrize('name', ['astronaut', 'astro_b', 'astro_c'])
def test_projected_iris_centres_are_on_the_dark_iris_blobs(name):
    """Where the truth puts each iris, the rendered image has its dark iris blob.

    ≤ 1.5 px at 640x480 (eye distance ~63 px), at neutral and turned, pitched and rolled.
    """
    scene = HeadScene(CAM640, face=name, glasses=False)
    for pose in (Pose(), Pose(yaw_deg=18), Pose(yaw_deg=-15, pitch_deg=8),
                 Pose(pitch_deg=-10, roll_deg=8)):
        img, truth = render_head_with_truth(scene, pose)
        gray = cv2.GaussianBlur(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), (3, 3), 0)
        assert truth.iris_visible.all()
        for xy in truth.iris_px:
            blob = _dark_blob(gray, xy, 6)
            assert np.hypot(*(blob - xy)) <= 1.5, (name, pose, xy, blob)


def test_neutral_iris_distance_is_the_ipd_through_the_pinhole():
    cfg = RenderConfig(eye_distance_mm=58.0, face_distance_mm=640.0)
    e = head_truth(HeadScene(cfg), Pose()).iris_px
    assert e[1, 0] - e[0, 0] == pytest.approx(300 * 58 / 640, rel=1e-9)
    assert e[0, 1] == pytest.approx(e[1, 1])


def _surface_xy(scene: HeadScene, pose: Pose):
    """Pixels hit by the head and the head-frame (x, y) mm each one shows."""
    cfg = scene.camera
    maps = depth_maps(scene.head_shape, cfg.eye_distance_mm)
    place = placement(cfg, scene.head_shape, pose)
    ys, xs = np.mgrid[0:cfg.height:2, 0:cfg.width:2].astype(np.float64)
    k = cfg.camera_matrix
    rays = np.stack([(xs.ravel() - k[0, 2]) / k[0, 0], (ys.ravel() - k[1, 2]) / k[1, 1],
                     np.ones(xs.size)], 1)
    hit, t = cast(maps, place, rays)
    p = place.to_head(rays[hit] * t[hit, None])
    return np.stack([xs.ravel()[hit], ys.ravel()[hit]], 1), p


def test_the_head_is_a_solid_not_a_card():
    """A card's image is a homography of its texture; the head's is not.

    Turned 30°, the best homography from image to face coordinates misses by centimetres (nose,
    cheek, sides), and the nose tip is well in front of the eyes.
    """
    scene = HeadScene(CAM640)
    px, p = _surface_xy(scene, Pose(yaw_deg=30))
    h, _ = cv2.findHomography(px, p[:, :2], 0)
    back = cv2.perspectiveTransform(px.reshape(-1, 1, 2), h).reshape(-1, 2)
    residual = np.hypot(*(back - p[:, :2]).T)
    assert np.percentile(residual, 95) > 8.0
    px0, p0 = _surface_xy(scene, Pose())
    h0, _ = cv2.findHomography(px0, p0[:, :2], 0)
    # even at neutral perspective of a relief differs from a plane, but less
    assert np.percentile(residual, 95) > 2 * np.percentile(
        np.hypot(*(cv2.perspectiveTransform(px0.reshape(-1, 1, 2), h0).reshape(-1, 2)
                   - p0[:, :2]).T), 95)
    assert p0[:, 2].min() < -15.0                       # nose tip ≥ 15 mm in front of the irises


def test_the_far_eye_is_hidden_when_the_head_turns_far():
    """Self-occlusion: the far eye goes behind the face's side.

    Turned 65° to the user's left, the far eye (the user's left, image right) is hidden, the
    near one is still seen; at 30° both are seen.
    """
    scene = HeadScene(CAM640)
    assert head_truth(scene, Pose(yaw_deg=30)).iris_visible.all()
    truth = head_truth(scene, Pose(yaw_deg=65))
    assert truth.iris_visible[0] and not truth.iris_visible[1]
    truth = head_truth(scene, Pose(yaw_deg=-65))
    assert not truth.iris_visible[0] and truth.iris_visible[1]


def test_rep103_signs():
    """Signs of yaw, pitch and roll per REP 103.

    β > 0 (user's left): irises and nose go to the image right, the nose more than the eyes;
    α > 0 (forward): irises go down; γ > 0 (toward the user's right shoulder): the user's right
    eye (image left) drops below the left one.
    """
    scene = HeadScene(CAM640)
    e0 = head_truth(scene, Pose()).iris_px
    e_left = head_truth(scene, Pose(yaw_deg=15)).iris_px
    assert e_left[:, 0].mean() > e0[:, 0].mean() + 5
    assert e_left[1, 0] - e_left[0, 0] < e0[1, 0] - e0[0, 0]          # foreshortened
    e_fwd = head_truth(scene, Pose(pitch_deg=10)).iris_px
    assert e_fwd[:, 1].mean() > e0[:, 1].mean() + 5
    e_roll = head_truth(scene, Pose(roll_deg=10)).iris_px
    assert e_roll[0, 1] > e_roll[1, 1] + 5
    cfg = scene.camera
    nose = np.array([[0.0, 44.0, -20.0]])                 # near the nose tip, head frame
    from headchair_vision.core.head3d import project
    n0 = project(cfg, placement(cfg, scene.head_shape, Pose()).to_camera(nose))[0]
    n1 = project(cfg, placement(cfg, scene.head_shape, Pose(yaw_deg=15)).to_camera(nose))[0]
    assert n1[0] - n0[0] > e_left[:, 0].mean() - e0[:, 0].mean()


def test_board_and_leaving_the_frame_hide_the_eyes():
    scene = HeadScene(RenderConfig())
    assert head_truth(scene, Pose(board=1.0)).eyes_visible == 0
    assert head_truth(scene, Pose(board=0.0)).eyes_visible == 2
    assert head_truth(scene, Pose(shift_mm=(420.0, 0.0))).eyes_visible == 0
    assert head_truth(scene, Pose(face_visible=False)).eyes_visible == 0
    covered = render_head(scene, Pose(board=1.0))
    free = render_head(scene, Pose())
    e = head_truth(scene, Pose()).iris_px.astype(int)
    assert not np.array_equal(covered[e[0, 1], e[0, 0]], free[e[0, 1], e[0, 0]])


def test_variant_faces_really_change_the_face():
    """Eye spacing inside the face, skin tone and brows differ from the photo they come from."""
    base = face_texture(face('astronaut'))
    wide = face_texture(face('astro_b'))
    close = face_texture(face('astro_c'))
    assert wide.eye_distance_px / base.eye_distance_px == pytest.approx(1.14, abs=0.02)
    assert close.eye_distance_px / base.eye_distance_px == pytest.approx(0.90, abs=0.02)

    def cheek_lightness(tex):
        x, y = np.array(tex.right_eye_px) + [0, 0.6 * tex.eye_distance_px]
        lab = cv2.cvtColor(tex.image, cv2.COLOR_BGR2LAB)
        return float(lab[int(y) - 3:int(y) + 3, int(x) - 3:int(x) + 3, 0].mean())
    assert cheek_lightness(wide) < 0.75 * cheek_lightness(base)
    # the moved irises are still dark blobs where the variant says they are
    gray = cv2.cvtColor(wide.image, cv2.COLOR_BGR2GRAY)
    for xy in (wide.right_eye_px, wide.left_eye_px):
        assert np.hypot(*(_dark_blob(gray, np.array(xy), 5) - xy)) <= 1.5
    assert len(FACES) >= 4 and len({f.photo for f in FACES.values()}) >= 2
    assert set(PHOTOS) == {'astronaut', 'messi'}


def test_every_script_starts_at_neutral_and_cases_render_with_truth():
    cfg = RenderConfig(width=160, height=120, focal_px=150.0)
    for name in SCRIPTS:
        poses = GTCase('x', HeadScene(cfg), name, 10.0).poses()
        p = poses[0].pose
        assert (p.yaw_deg, p.pitch_deg, p.roll_deg, p.board) == (0.0, 0.0, 0.0, 0.0)
    frames = list(render_case(GTCase('x', HeadScene(cfg, face='astro_c'), 'sweep_first_frame',
                                     10.0)))
    assert frames[1][0].pose.yaw_deg > 0.3                 # moving from the second frame on
    assert frames[3][0].pose.yaw_deg > 3.0
    assert all(f[1].shape == (120, 160, 3) for f in frames)


def _lit_ratios(yaw_deg: float) -> np.ndarray:
    """Lit / unlit grey level: user's right cheek, left cheek, forehead, background corner."""
    out = []
    for light in (None, (60.0, 20.0, 0.3)):
        img, tr = render_head_with_truth(HeadScene(CAM640, light=light), Pose(yaw_deg=yaw_deg))
        g = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
        d = float(np.hypot(*(tr.iris_px[1] - tr.iris_px[0])))
        h = int(0.08 * d)
        spots = [(x + side * d, y + 0.6 * d) for (x, y), side in zip(tr.iris_px, (-0.15, 0.15))]
        spots.append((tr.iris_px[:, 0].mean(), tr.iris_px[:, 1].mean() - 0.5 * d))
        out.append([g[int(y) - h:int(y) + h + 1, int(x) - h:int(x) + h + 1].mean()
                    for x, y in spots] + [g[5:20, 5:20].mean()])
    return np.array(out[1]) / np.array(out[0])


def test_a_key_light_shades_the_head_by_its_own_relief_and_follows_the_turn():
    """A light on the user's left (a window beside the chair) darkens the right cheek.

    The shading comes from the head's surface normals, so it moves across the face as the head
    turns (what a template cut at the neutral pose does not see); the background is unlit.
    """
    neutral = _lit_ratios(0.0)
    assert neutral[0] < 0.7 and neutral[1] > 1.1, neutral       # far cheek dark, near one lit
    assert neutral[3] == pytest.approx(1.0)
    toward, away = _lit_ratios(20.0), _lit_ratios(-20.0)
    assert toward[2] > 1.4 * away[2], (toward, away)             # the forehead turns into it
