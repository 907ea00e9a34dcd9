"""A recorded experiment as numpy time series, one table per topic.

Columns come from the message *type* (HeadAngles, Twist, Odometry, ...), so the report works on
remapped topics too. Two clocks are kept apart on purpose: ``recv`` is when the recorder got the
message (the bag's timestamp) and ``stamp`` is the message's header.stamp, which for everything
derived from a camera frame is that frame's capture time, so ``recv - stamp`` is the latency
from capture to the recorder. Images are not deserialized: only their stamp is read.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple, Union

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from .errors import ExperimentError
from .replay import header_stamp_ns
from .typestore import build_typestore

__all__ = ['TopicSeries', 'Experiment', 'load_experiment']

_NS = 1e-9


def _stamp(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * _NS


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


_Row = Tuple[float, ...]
_EXTRACT: Dict[str, Tuple[Tuple[str, ...], Callable[[Any], _Row]]] = {
    'headchair_msgs/msg/HeadAngles': (
        ('stamp', 'alpha', 'beta', 'gamma', 'alpha_valid', 'beta_valid', 'source'),
        lambda m: (_stamp(m.header), m.alpha, m.beta, m.gamma, m.alpha_valid, m.beta_valid,
                   m.source)),
    'headchair_msgs/msg/FaceFeatures': (
        ('stamp', 'face_found', 'left_eye', 'right_eye', 'num_corners', 'localizer'),
        lambda m: (_stamp(m.header), m.face_found, m.left_eye.state, m.right_eye.state,
                   m.num_corners, m.localizer)),
    'geometry_msgs/msg/Twist': (
        ('u', 'w'), lambda m: (m.linear.x, m.angular.z)),
    'geometry_msgs/msg/TwistStamped': (
        ('stamp', 'u', 'w'), lambda m: (_stamp(m.header), m.twist.linear.x, m.twist.angular.z)),
    'nav_msgs/msg/Odometry': (
        ('stamp', 'x', 'y', 'yaw', 'u', 'w'),
        lambda m: (_stamp(m.header), m.pose.pose.position.x, m.pose.pose.position.y,
                   _yaw(m.pose.pose.orientation), m.twist.twist.linear.x,
                   m.twist.twist.angular.z)),
    'headchair_msgs/msg/ChairState': (
        ('stamp', 'u', 'w', 'link_state', 'fault_flags'),
        lambda m: (_stamp(m.header), m.linear_velocity, m.angular_velocity, m.link_state,
                   m.fault_flags)),
    'headchair_msgs/msg/ControlStatus': (
        ('stamp', 'state', 'calibrated', 'enabled', 'estop', 'source_stamp', 'u', 'w'),
        lambda m: (_stamp(m.header), m.state, m.calibrated, m.enabled, m.estop,
                   m.source_stamp.sec + m.source_stamp.nanosec * _NS, m.linear_velocity,
                   m.angular_velocity)),
    'std_msgs/msg/Bool': (('data',), lambda m: (m.data,)),
}
# Text carried next to the numbers (reasons for safety stops, diagnostic messages).
_TEXT: Dict[str, Callable[[Any], List[str]]] = {
    'headchair_msgs/msg/ControlStatus': lambda m: [m.reason],
}
_HEADER_ONLY = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CameraInfo')


@dataclass
class TopicSeries:
    """One topic: receive times (s since the epoch), numeric columns and per-message text."""

    msgtype: str
    recv: np.ndarray
    cols: Dict[str, np.ndarray] = field(default_factory=dict)
    text: List[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.recv.size)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.cols[name]


@dataclass
class Experiment:
    """Every topic of one bag, plus diagnostics as (recv, level, name, message) rows."""

    path: Path
    start: float
    duration: float
    topics: Dict[str, TopicSeries]
    counts: Dict[str, int]
    diagnostics: List[Tuple[float, int, str, str]]

    @property
    def t0(self) -> float:
        """Time origin of plots: the first camera frame's stamp, else the bag's start (s)."""
        frames = self.topics.get('/camera/image_raw')
        return float(frames['stamp'][0]) if frames is not None and len(frames) else self.start

    def get(self, topic: str) -> TopicSeries:
        """The topic's series; an empty one when the bag does not have it."""
        return self.topics.get(topic, TopicSeries('', np.empty(0)))


def load_experiment(path: Union[str, Path]) -> Experiment:
    """Read a rosbag2 folder into an Experiment (ExperimentError when unreadable)."""
    path = Path(path)
    store = build_typestore()
    rows: Dict[str, List[_Row]] = {}
    recv: Dict[str, List[float]] = {}
    text: Dict[str, List[str]] = {}
    types: Dict[str, str] = {}
    diags: List[Tuple[float, int, str, str]] = []
    try:
        with Reader(path) as reader:
            start, duration = reader.start_time * _NS, reader.duration * _NS
            counts = {c.topic: c.msgcount for c in reader.connections}
            for conn, t_ns, data in reader.messages():
                msgtype, topic = conn.msgtype, conn.topic
                types[topic] = msgtype
                t = t_ns * _NS
                if msgtype in _HEADER_ONLY:
                    rows.setdefault(topic, []).append((header_stamp_ns(bytes(data)) * _NS,))
                elif msgtype == 'diagnostic_msgs/msg/DiagnosticArray':
                    msg = store.deserialize_cdr(bytes(data), msgtype)
                    diags.extend((t, int.from_bytes(s.level, 'little') if isinstance(
                        s.level, bytes) else int(s.level), s.name, s.message)
                        for s in msg.status)
                    rows.setdefault(topic, []).append((_stamp(msg.header),))
                elif msgtype in _EXTRACT:
                    msg = store.deserialize_cdr(bytes(data), msgtype)
                    rows.setdefault(topic, []).append(_EXTRACT[msgtype][1](msg))
                    if msgtype in _TEXT:
                        text.setdefault(topic, []).extend(_TEXT[msgtype](msg))
                else:
                    rows.setdefault(topic, []).append(())
                recv.setdefault(topic, []).append(t)
    except (ReaderError, OSError, KeyError) as exc:
        raise ExperimentError(f'cannot read bag {path}: {exc}') from None
    topics = {}
    for topic, values in rows.items():
        msgtype = types[topic]
        names: Tuple[str, ...] = ('stamp',) if msgtype in _HEADER_ONLY or \
            msgtype == 'diagnostic_msgs/msg/DiagnosticArray' else \
            _EXTRACT.get(msgtype, ((), None))[0]
        table = np.array(values, dtype=float).reshape(len(values), len(names))
        topics[topic] = TopicSeries(msgtype, np.array(recv[topic]),
                                    {n: table[:, i] for i, n in enumerate(names)},
                                    text.get(topic, []))
    return Experiment(path, start, duration, topics, counts, diags)
