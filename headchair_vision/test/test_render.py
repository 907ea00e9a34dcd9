"""Ground-truth renderer: geometry, signs, options, sequences, video + CSV output."""
from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest

from headchair_vision.core.errors import VisionError
from headchair_vision.core.render import (Pose, RenderConfig, eyes_in_frame, plane_homography,
                                          render_frame, true_eye_pixels)
from headchair_vision.core.sequences import (driving_script, sample, sequence, static_test,
                                             write_sequence)
from headchair_vision.core.skin import equalized_luminance


def test_neutral_eyes_are_63_mm_apart_at_600_mm():
    """At neutral the pupils are f * 63 / 600 = 31.5 px apart and level."""
    cfg = RenderConfig()
    e = true_eye_pixels(cfg, Pose())
    assert e[1, 0] - e[0, 0] == pytest.approx(300 * 63 / 600, abs=1e-9)
    assert e[0, 1] == pytest.approx(e[1, 1])


def test_yaw_left_moves_eyes_right_by_pivot_lever():
    """β > 0 (user's left) shifts the eye midpoint to the image right by ~f r sin β / Z."""
    cfg = RenderConfig()
    mid0 = true_eye_pixels(cfg, Pose()).mean(axis=0)
    mid = true_eye_pixels(cfg, Pose(yaw_deg=10)).mean(axis=0)
    assert mid[0] - mid0[0] == pytest.approx(300 * 100 * np.sin(np.radians(10)) / 600, rel=0.05)
    down = true_eye_pixels(cfg, Pose(pitch_deg=10)).mean(axis=0)
    assert down[1] > mid0[1] + 4                      # α > 0 forward: eyes go down


def test_rendered_pupils_are_where_the_geometry_says():
    """The darkest spot near each projected pupil lies on the pupil (texture registration)."""
    cfg = RenderConfig(width=640, height=480, focal_px=600, background='plain')
    for pose in (Pose(), Pose(yaw_deg=15), Pose(yaw_deg=-10, pitch_deg=8)):
        gray = cv2.GaussianBlur(cv2.cvtColor(render_frame(cfg, pose), cv2.COLOR_BGR2GRAY),
                                (5, 5), 0)
        for x, y in true_eye_pixels(cfg, pose):
            xi, yi = int(round(x)), int(round(y))
            win = gray[yi - 5:yi + 6, xi - 5:xi + 6]
            dy, dx = np.unravel_index(np.argmin(win), win.shape)
            assert np.hypot(dx - 5, dy - 5) <= 2.5        # pupil radius at 640x480 is ~3 px


def test_homography_maps_photo_eyes_to_projected_eyes():
    """The plane homography sends the photo's pupils to the projected 3D pupils."""
    from headchair_vision.core.render import ASTRONAUT_LEFT_EYE_PX, ASTRONAUT_RIGHT_EYE_PX
    cfg = RenderConfig()
    pose = Pose(yaw_deg=17, pitch_deg=-6)
    h = plane_homography(cfg, pose)
    src = np.array([ASTRONAUT_RIGHT_EYE_PX, ASTRONAUT_LEFT_EYE_PX], np.float64).reshape(-1, 1, 2)
    dst = cv2.perspectiveTransform(src, h).reshape(-1, 2)
    e = true_eye_pixels(cfg, pose)
    # the photo's eyes are de-rolled onto a level line; the residual is the photo's roll only
    assert np.abs(dst - e).max() < 0.05


def test_options_gain_noise_jpeg_and_face_loss():
    """Gain scales brightness, noise is seeded, JPEG changes pixels, face-out leaves background."""
    cfg = RenderConfig(background='plain')
    base = render_frame(cfg, Pose()).astype(float)
    dark = render_frame(cfg, Pose(gain=0.6)).astype(float)
    assert dark.mean() == pytest.approx(0.6 * base.mean(), rel=0.02)
    noisy = RenderConfig(background='plain', noise_sigma=5.0)
    assert np.array_equal(render_frame(noisy, Pose(), 3), render_frame(noisy, Pose(), 3))
    assert not np.array_equal(render_frame(noisy, Pose(), 3), render_frame(noisy, Pose(), 4))
    jpeg = render_frame(RenderConfig(background='plain', jpeg_quality=30), Pose())
    assert 0.5 < np.abs(jpeg - base).mean() < 10
    empty = render_frame(cfg, Pose(face_visible=False))
    assert np.ptp(empty.reshape(-1, 3), axis=0).max() == 0          # plain wall only
    assert not eyes_in_frame(cfg, Pose(face_visible=False))
    with pytest.raises(VisionError, match='background'):
        RenderConfig(background='beach')


def test_closed_eyes_remove_the_dark_pupils():
    """Painted lids: the pupil neighbourhood becomes skin-bright."""
    cfg = RenderConfig(background='plain')
    gray_open = equalized_luminance(render_frame(cfg, Pose()))
    gray_shut = equalized_luminance(render_frame(cfg, Pose(eyes_closed=True)))
    for x, y in true_eye_pixels(cfg, Pose()):
        xi, yi = int(round(x)), int(round(y))
        patch = (slice(yi - 1, yi + 2), slice(xi - 1, xi + 2))
        assert gray_shut[patch].mean() > gray_open[patch].mean() + 40


def test_static_test_holds_every_level():
    """The paper's static test holds 0, ±5, ±10, ±15, ±20° with settled frames at each."""
    poses = sample(static_test(), 30.0)
    settled = {round(fp.pose.yaw_deg) for fp in poses if fp.settled}
    assert settled == {0, 5, -5, 10, -10, 15, -15, 20, -20}
    assert all(abs(fp.pose.yaw_deg) <= 20 + 1e-9 for fp in poses)


def test_driving_script_shape():
    """Neutral 4 s first (auto-enable takes ~2.4 s), then pitch, yaw holds, face loss, lighting."""
    poses = sample(driving_script(), 30.0)
    assert all(fp.pose.yaw_deg == 0 and fp.pose.pitch_deg == 0 for fp in poses[:120])
    yaws = [fp.pose.yaw_deg for fp in poses]
    assert max(yaws) == pytest.approx(15) and min(yaws) == pytest.approx(-15)
    assert max(fp.pose.pitch_deg for fp in poses) == pytest.approx(15)
    assert min(fp.pose.pitch_deg for fp in poses) < -10
    assert any(not fp.pose.face_visible for fp in poses)
    assert min(fp.pose.gain for fp in poses) == pytest.approx(0.7)
    with pytest.raises(VisionError, match='unknown sequence'):
        sequence('nope')


def test_write_sequence_video_and_csv(tmp_path):
    """The video decodes to as many frames as the CSV has rows, with the true angles."""
    cfg = RenderConfig()
    poses = sequence('face_loss')[:40]
    write_sequence(cfg, poses, tmp_path / 'v.avi', tmp_path / 'gt.csv')
    cap = cv2.VideoCapture(str(tmp_path / 'v.avi'))
    n = 0
    while cap.read()[0]:
        n += 1
    rows = list(csv.DictReader(open(tmp_path / 'gt.csv')))
    assert n == len(rows) == 40
    assert float(rows[0]['right_eye_x']) == pytest.approx(144.25)
    assert rows[-1]['face_visible'] == '0' and rows[-1]['left_eye_x'] == 'nan'
