"""JPEG frames for a camera on another computer: size, fidelity, and bad data refused."""
from __future__ import annotations

import numpy as np
import pytest
from std_msgs.msg import Header

from headchair_vision.compressed import bgr_to_compressed, compressed_to_bgr
from headchair_vision.core.errors import FrameError
from headchair_vision.core.render import Pose, RenderConfig, render_frame


def _face() -> np.ndarray:
    return render_frame(RenderConfig(), Pose(yaw_deg=10.0, pitch_deg=5.0))


def test_rendered_face_round_trips_small_and_close() -> None:
    frame = _face()
    msg = bgr_to_compressed(frame, Header(frame_id='camera_optical_frame'), 80)
    assert msg.format == 'bgr8; jpeg compressed bgr8'
    assert len(msg.data) < frame.nbytes / 10, f'{len(msg.data)} B for a {frame.nbytes} B frame'
    back = compressed_to_bgr(msg)
    assert back.shape == frame.shape
    assert np.mean(np.abs(back.astype(float) - frame)) < 3.0


def test_quality_trades_size() -> None:
    frame = _face()
    sizes = [len(bgr_to_compressed(frame, Header(), q).data) for q in (30, 60, 95)]
    assert sizes[0] < sizes[1] < sizes[2]


@pytest.mark.parametrize('fmt, data', [('jpeg', b''), ('jpeg', b'\xff\xd8 not a jpeg'),
                                       ('bmp', b'BM')])
def test_undecodable_or_unknown_format_is_a_frame_error(fmt: str, data: bytes) -> None:
    msg = bgr_to_compressed(_face(), Header(), 80)
    msg.format, msg.data = fmt, data
    with pytest.raises(FrameError):
        compressed_to_bgr(msg)
