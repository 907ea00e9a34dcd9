"""Offline frame readers for headchair_estimate: video file, image folder, rosbag2 folder.

Each yields :class:`OfflineFrame` (index, stamp in s, BGR frame or None when a frame cannot be
decoded: the frame still gets a CSV row, with NaNs). Bags are read with ``rosbags`` (pure
Python), sensor_msgs/msg/Image (bgr8, rgb8, mono8) and sensor_msgs/msg/CompressedImage.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
from typing import Iterator, Optional

import cv2
import numpy as np

from .errors import FrameError, SourceError
from .sources import list_images

IMAGE_TYPES = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage')


@dataclasses.dataclass(frozen=True)
class OfflineFrame:
    index: int
    stamp_s: float
    frame: Optional[np.ndarray]
    error: str = ''


def _decode_raw(msg: object) -> np.ndarray:
    """rosbags-deserialized sensor_msgs/Image -> BGR (same checks as vision_node's decoder)."""
    enc = str(msg.encoding).lower()
    channels = {'bgr8': 3, 'rgb8': 3, 'mono8': 1}.get(enc)
    if channels is None:
        raise FrameError(f'unsupported encoding {msg.encoding!r}')
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, np.uint8)
    if h == 0 or w == 0 or step < w * channels or data.size < step * h:
        raise FrameError(f'bad image geometry {w}x{h} step {step}, {data.size} bytes')
    arr = data[:step * h].reshape(h, step)[:, :w * channels].reshape(h, w, channels)
    if enc == 'rgb8':
        return cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
    if enc == 'mono8':
        return cv2.cvtColor(arr, cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(arr)


def _decode_compressed(msg: object) -> np.ndarray:
    frame = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
    if frame is None:
        raise FrameError(f'cannot decode CompressedImage ({msg.format!r})')
    return frame


def is_bag(path: str) -> bool:
    return os.path.isdir(path) and os.path.isfile(os.path.join(path, 'metadata.yaml'))


def read_bag(path: str, topic: str = '') -> Iterator[OfflineFrame]:
    """Image frames of one topic of a rosbag2 folder (``topic`` empty: the only image topic)."""
    from rosbags.highlevel import AnyReader
    from rosbags.highlevel.anyreader import AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    try:
        reader = AnyReader([pathlib.Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except (AnyReaderError, OSError) as exc:
        raise SourceError(f'cannot open bag {path}: {exc}') from None
    try:
        conns = [c for c in reader.connections if c.msgtype in IMAGE_TYPES]
        if topic:
            conns = [c for c in conns if c.topic == topic]
        topics = sorted({c.topic for c in conns})
        if not topics:
            raise SourceError(f'bag {path} has no image topic {topic!r}' if topic
                              else f'bag {path} has no sensor_msgs Image/CompressedImage topic')
        if len(topics) > 1:
            raise SourceError(f'bag {path} has several image topics {topics}: '
                              'choose one with --topic')
        for i, (conn, t_ns, raw) in enumerate(reader.messages(connections=conns)):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 or t_ns * 1e-9
            try:
                frame = (_decode_compressed(msg) if conn.msgtype.endswith('CompressedImage')
                         else _decode_raw(msg))
                yield OfflineFrame(i, stamp, frame)
            except FrameError as exc:
                yield OfflineFrame(i, stamp, None, str(exc))
    finally:
        reader.close()


def read_video(path: str) -> Iterator[OfflineFrame]:
    """Frames of a video file; stamps from the container (CAP_PROP_POS_MSEC)."""
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        raise SourceError(f'cannot open video {path}')
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    try:
        i = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            msec = cap.get(cv2.CAP_PROP_POS_MSEC)
            stamp = msec * 1e-3 if msec > 0 or i == 0 else i / fps
            yield OfflineFrame(i, stamp, frame)
            i += 1
        if i == 0:
            raise SourceError(f'video {path} has no decodable frame')
    finally:
        cap.release()


def read_folder(path: str, fps: float = 30.0) -> Iterator[OfflineFrame]:
    """Images of a folder in name order; stamp = index / fps."""
    files = list_images(path)
    if not files:
        raise SourceError(f'folder {path} holds no images')
    for i, f in enumerate(files):
        frame = cv2.imread(str(f), cv2.IMREAD_COLOR)
        yield OfflineFrame(i, i / fps, frame, '' if frame is not None else f'cannot read {f.name}')


def read_input(path: str, topic: str = '', fps: float = 30.0) -> Iterator[OfflineFrame]:
    """Dispatch on the kind of ``path``: bag folder, image folder or video file."""
    if not os.path.exists(path):
        raise SourceError(f'input {path} does not exist')
    if is_bag(path):
        return read_bag(path, topic)
    if os.path.isdir(path):
        return read_folder(path, fps)
    return read_video(path)


def count_frames(path: str) -> Optional[int]:
    """Frame count for the progress bar when cheap to know (video, folder), else None."""
    if is_bag(path):
        return None
    if os.path.isdir(path):
        return len(list_images(path))
    cap = cv2.VideoCapture(path)
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    cap.release()
    return n or None
