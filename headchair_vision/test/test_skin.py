"""Steps 1-4: equalization, Eq. 1, thresholds, largest region, moments ellipse, plausibility."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from headchair_vision.core.errors import FrameError
from headchair_vision.core.render import Pose, RenderConfig, render_frame, true_eye_pixels
from headchair_vision.core.skin import (Ellipse, decimated, ellipse_from_moments,
                                        equalize_channels, equalized_luminance, largest_region,
                                        plausible_face, skin_face, skin_mask, to_ycbcr)


def test_eq1_matches_bt601_and_grey_has_no_chroma(frontal):
    """Eq. 1 gives OpenCV's YCrCb to ±1 grey level; a grey pixel has Cb = Cr = 128."""
    img = frontal[1]
    ours = to_ycbcr(img).astype(int)
    ref = cv2.cvtColor(img, cv2.COLOR_BGR2YCrCb).astype(int)
    assert np.abs(ours[..., 0] - ref[..., 0]).max() <= 1
    assert np.abs(ours[..., 1] - ref[..., 2]).max() <= 1     # Cb
    assert np.abs(ours[..., 2] - ref[..., 1]).max() <= 1     # Cr
    grey = np.full((8, 8, 3), 90, np.uint8)
    assert np.all(to_ycbcr(grey)[..., 1:] == 128)


def test_thresholds_are_exclusive():
    """130 < Cr < 170 and 70 < Cb < 127: the bounds themselves are not skin."""
    ycc = np.zeros((1, 4, 3), np.uint8)
    ycc[0, :, 0] = 100
    ycc[0, :, 1] = [100, 100, 70, 127]
    ycc[0, :, 2] = [131, 130, 150, 150]
    assert skin_mask(ycc)[0].tolist() == [255, 0, 0, 0]


def test_equalization_choice_y_only():
    """Y equalization stretches contrast; per-channel equalization loses the face on plain walls."""
    cfg = RenderConfig(background='plain')
    img = render_frame(cfg, Pose(gain=0.6))
    y = equalized_luminance(img)
    assert y.max() == 255 and y.min() == 0
    assert equalize_channels(img).shape == img.shape
    face_y, _ = skin_face(img, equalize='y')
    face_rgb, _ = skin_face(img, equalize='rgb')
    assert plausible_face(face_y, cfg.width, cfg.height)
    assert not plausible_face(face_rgb, cfg.width, cfg.height)
    with pytest.raises(ValueError):
        skin_face(img, equalize='hsv')


@pytest.mark.parametrize('gain', [0.6, 1.0, 1.4])
def test_skin_face_finds_the_head_over_gains(gain):
    """Largest skin region + moments ellipse contains both eyes for gains 0.6-1.4."""
    cfg = RenderConfig()
    pose = Pose(gain=gain)
    face, region = skin_face(render_frame(cfg, pose))
    assert plausible_face(face, cfg.width, cfg.height)
    inside = face.mask((cfg.height, cfg.width))
    for x, y in true_eye_pixels(cfg, pose):
        assert inside[int(y), int(x)] == 255
    assert region.dtype == np.uint8


def test_largest_region_and_moments_of_a_known_ellipse():
    """Moments of a drawn ellipse give back its centre, full axes and orientation."""
    mask = np.zeros((200, 200), np.uint8)
    cv2.ellipse(mask, (90, 110), (60, 30), 30, 0, 360, 255, -1)
    cv2.circle(mask, (15, 15), 5, 255, -1)                       # a smaller distractor
    region = largest_region(mask)
    assert region[15, 15] == 0
    e = ellipse_from_moments(region)
    assert (e.cx, e.cy) == pytest.approx((90, 110), abs=0.5)
    assert (e.l1, e.l2) == pytest.approx((120, 60), rel=0.03)
    assert np.degrees(e.angle) % 180 == pytest.approx(30, abs=1.0)
    assert largest_region(np.zeros((10, 10), np.uint8)) is None


def test_plausibility_rejects_walls_slivers_and_jumps():
    """A frame-filling, sideways, sparse or jumping region is not a face."""
    w, h = 320, 240
    face = Ellipse(160, 120, 110, 90, np.pi / 2, 0.9 * np.pi * 110 * 90 / 4)
    assert plausible_face(face, w, h)
    assert not plausible_face(Ellipse(160, 120, 400, 300, 0, 90000), w, h)        # wall
    assert not plausible_face(Ellipse(160, 120, 150, 40, 0.0, 4000), w, h)        # sideways sliver
    assert not plausible_face(Ellipse(160, 120, 110, 90, np.pi / 2, 1000), w, h)  # sparse
    moved = Ellipse(60, 40, 110, 90, np.pi / 2, face.area)
    assert not plausible_face(moved, w, h, previous=face)
    assert not plausible_face(None, w, h)


def test_skin_background_is_implausible():
    """On a skin-coloured wall the largest skin region is the wall (the Haar fallback's case)."""
    cfg = RenderConfig(background='skin')
    face, _ = skin_face(render_frame(cfg, Pose()))
    assert not plausible_face(face, cfg.width, cfg.height)


def test_bad_frames_raise():
    """Non-BGR input is a FrameError, not a crash deep in OpenCV."""
    with pytest.raises(FrameError):
        to_ycbcr(np.zeros((10, 10), np.uint8))
    with pytest.raises(FrameError):
        equalized_luminance(np.zeros((10, 10, 3), np.float32))


@pytest.mark.parametrize('shape', [(240, 320), (480, 640), (720, 960), (241, 322), (479, 641)])
@pytest.mark.parametrize('k', [1, 2, 3, 4, 6, 8])
def test_decimated_is_every_kth_pixel(shape, k):
    """The segmented image is exactly bgr[::k, ::k] whichever path copies it (sizes odd or not)."""
    rng = np.random.default_rng(k)
    bgr = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
    small = decimated(bgr, k)
    np.testing.assert_array_equal(small, bgr[::k, ::k])
    assert small.flags['C_CONTIGUOUS']
