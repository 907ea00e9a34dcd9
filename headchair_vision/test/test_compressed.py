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


def test_camera_jpeg_stream_drives_vision_with_compressed_input(
        spinner, collector_factory, vision_calibrator):
    """camera_node's JPEG stream into vision_node (compressed_input): valid β_p, camera stamps."""
    from headchair_msgs.msg import HeadAngles
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CompressedImage

    from headchair_vision.camera_node import CameraNode
    from headchair_vision.vision_node import VisionNode

    def params(**kw):
        return [Parameter(k, value=v) for k, v in kw.items()]

    spinner.add(CameraNode(context=spinner.context, parameter_overrides=params(
        source='render', sequence='static', fps=30.0, jpeg_quality=80, wait_for_subscribers=2)))
    spinner.add(VisionNode(context=spinner.context,
                           parameter_overrides=params(compressed_input=True)))
    vision_calibrator()
    probe = spinner.add(CameraNode.__mro__[1]('probe', context=spinner.context))
    jpegs, poses = collector_factory(), collector_factory()
    best = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    probe.create_subscription(CompressedImage, '/camera/image_raw/compressed', jpegs, best)
    probe.create_subscription(HeadAngles, '/headchair/pose/homography', poses,
                              QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    assert spinner.spin_until(lambda: sum(m.beta_valid for m in poses.msgs) >= 10, 20.0), \
        f'{len(jpegs)} JPEG frames, {len(poses)} poses, none valid'
    stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in jpegs.msgs}
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) in stamps for m in poses.msgs[:5])
    assert all(len(m.data) < 320 * 240 * 3 / 10 for m in jpegs.msgs)
