"""Image / CameraInfo / FaceFeatures / HeadAngles conversions."""
from __future__ import annotations

import math

import numpy as np
import pytest
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from headchair_vision.conversions import (bgr_to_image, camera_info_to_k, homography_angles,
                                          image_to_bgr, intrinsics_to_camera_info,
                                          result_to_features, result_to_head_angles)
from headchair_vision.core.errors import FrameError
from headchair_vision.core.pipeline import FrameResult
from headchair_vision.core.sources import Intrinsics


def test_image_round_trip_and_encodings():
    """bgr8 round-trips; rgb8 is swapped; mono8 becomes grey BGR; padded rows are honoured."""
    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (6, 5, 3)).astype(np.uint8)
    msg = bgr_to_image(img, Header())
    assert np.array_equal(image_to_bgr(msg), img)
    rgb = Image(height=6, width=5, encoding='rgb8', step=15, data=img[..., ::-1].tobytes())
    assert np.array_equal(image_to_bgr(rgb), img)
    padded = np.zeros((6, 8), np.uint8)
    padded[:, :5] = img[..., 0]
    mono = Image(height=6, width=5, encoding='mono8', step=8, data=padded.tobytes())
    out = image_to_bgr(mono)
    assert out.shape == (6, 5, 3) and np.array_equal(out[..., 2], img[..., 0])


@pytest.mark.parametrize('kw, reason', [
    (dict(encoding='16UC1'), 'unsupported'), (dict(step=4), 'step'),
    (dict(data=b'\0' * 10), 'truncated'), (dict(height=0), 'zero-size')])
def test_bad_images_raise_with_reason(kw, reason):
    base = dict(height=6, width=5, encoding='bgr8', step=15, data=b'\0' * 90)
    base.update(kw)
    with pytest.raises(FrameError, match=reason):
        image_to_bgr(Image(**base))


def test_camera_info_round_trip():
    intr = Intrinsics.from_focal(320, 240, 300.0)
    msg = intrinsics_to_camera_info(intr, Header())
    assert np.array_equal(camera_info_to_k(msg), intr.k)
    msg.k = [0.0] * 9
    assert camera_info_to_k(msg) is None


def test_invalid_results_are_nan_never_stale():
    """No face -> NaN ellipse, LOST eyes, invalid β (NaN) with the frame's header."""
    h = Header(frame_id='cam')
    h.stamp.sec = 7
    res = FrameResult(stamp=7.0)
    f = result_to_features(res, h)
    assert not f.face_found and math.isnan(f.ellipse_cx) and f.left_eye.state == 0
    assert math.isnan(f.right_eye.x)
    a = result_to_head_angles(res, h)
    assert not a.beta_valid and math.isnan(a.beta) and a.header.stamp.sec == 7
    assert not a.alpha_valid and math.isnan(a.alpha)
    ok = homography_angles(h, 0.1, 0.001)
    assert ok.beta_valid and ok.beta == 0.1
    assert not homography_angles(h, 0.1, float('nan')).beta_valid
