"""camera_node plays a video file at the file's own frame rate unless told otherwise."""
from __future__ import annotations

import cv2
import numpy as np
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image

from headchair_common.qos import image_qos
from headchair_vision.camera_node import CameraNode
from headchair_common.stamps import stamp_to_seconds


def _video(path, fps: float, frames: int) -> str:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*'MJPG'), fps, (64, 48))
    for i in range(frames):
        writer.write(np.full((48, 64, 3), 10 * i, np.uint8))
    writer.release()
    return str(path)


def _play(spinner, collector_factory, source: str, **kw) -> np.ndarray:
    cam = spinner.add(CameraNode(context=spinner.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in dict(source=source, exit_at_end=True, **kw).items()]))
    probe = spinner.add(cam.__class__.__mro__[1]('rateprobe', context=spinner.context))
    images = collector_factory()
    probe.create_subscription(Image, '/camera/image_raw', images, image_qos())
    assert spinner.spin_until(lambda: cam.done, 10.0)
    spinner.spin_for(0.2)
    return np.array([stamp_to_seconds(m.header.stamp) for m in images.msgs])


def test_a_10_fps_video_plays_at_10_fps(spinner, collector_factory, tmp_path) -> None:
    """12 frames of a 10 fps file: every frame, 0.1 s apart (was 1/30 s: 3x fast)."""
    stamps = _play(spinner, collector_factory, _video(tmp_path / 'ten.avi', 10.0, 12))
    assert len(stamps) == 12
    gaps = np.diff(stamps)
    assert abs(float(np.median(gaps)) - 0.1) < 0.01, gaps
    assert 1.0 <= stamps[-1] - stamps[0] <= 1.4


def test_fps_parameter_overrides_the_file(spinner, collector_factory, tmp_path) -> None:
    """fps set explicitly paces the same file at that rate (here 30 Hz)."""
    stamps = _play(spinner, collector_factory, _video(tmp_path / 'ten.avi', 10.0, 12), fps=30.0)
    assert len(stamps) == 12 and 0.02 < float(np.median(np.diff(stamps))) < 0.06
