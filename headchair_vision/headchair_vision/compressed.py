"""sensor_msgs/CompressedImage (JPEG) to and from BGR frames, for a camera on another computer.

A 640x480 bgr8 stream at 30 fps is 27 MB/s, more than most links carry; JPEG brings a rendered
face to a few tens of kB per frame. The topic follows image_transport's naming
(``<image topic>/compressed``, format ``bgr8; jpeg compressed bgr8``) so ROS tools that know
that transport can read it too.
"""
from __future__ import annotations

import cv2
import numpy as np
from sensor_msgs.msg import CompressedImage
from std_msgs.msg import Header

from .core.errors import FrameError

FORMAT = 'bgr8; jpeg compressed bgr8'


def bgr_to_compressed(frame: np.ndarray, header: Header, quality: int) -> CompressedImage:
    """JPEG-encode an HxWx3 uint8 BGR frame at ``quality`` (1-100)."""
    ok, buf = cv2.imencode('.jpg', frame, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise ValueError(f'JPEG encoding failed for a {frame.shape} frame')
    return CompressedImage(header=header, format=FORMAT, data=buf.tobytes())


def compressed_to_bgr(msg: CompressedImage) -> np.ndarray:
    """Decode a JPEG/PNG CompressedImage to HxWx3 BGR; FrameError for anything undecodable."""
    fmt = msg.format.lower()
    if 'jpeg' not in fmt and 'png' not in fmt:
        raise FrameError(f'unsupported compressed format {msg.format!r} (accepted: jpeg, png)')
    data = np.frombuffer(bytes(msg.data), np.uint8)
    frame = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if frame is None:
        raise FrameError(f'cannot decode a {data.size}-byte {msg.format!r} image')
    return frame
