"""Calibration <-> headchair_msgs/VisionCalibration fields, without importing rclpy.

The same two functions serve vision_node (an rclpy message) and headchair_estimate (a message
deserialized from a bag by rosbags): both have the fields of VisionCalibration.msg. Lengths in
the message are metres (REP 103), in the core millimetres.
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from .calibration import Calibration
from .geometry import HeadGeometry


def fill_calibration_msg(msg: Any, cal: Optional[Calibration], geometry: HeadGeometry) -> Any:
    """Write ``cal`` (None: not calibrated) and the geometry in use into ``msg``; returns it."""
    g = cal.geometry if cal is not None and cal.geometry is not None else geometry
    msg.eye_distance = g.eye_distance_mm * 1e-3
    msg.pivot_distance = g.pivot_behind_mm * 1e-3
    msg.geometry_source = g.source
    msg.geometry_frames = int(g.frames)
    msg.turn = [float(np.radians(t)) for t in g.turn_deg]
    msg.geometry_residual_px = float(g.residual_px) if np.isfinite(g.residual_px) else 0.0
    msg.calibrated = cal is not None
    if cal is None:
        return msg
    msg.right_eye_px = [float(v) for v in cal.right_eye]
    msg.left_eye_px = [float(v) for v in cal.left_eye]
    msg.camera_matrix = [float(v) for v in np.asarray(cal.camera_matrix, float).ravel()]
    msg.neutral_stamps = [float(s) for s in cal.stamps]
    h, w = cal.right_template.shape
    msg.template_width, msg.template_height = int(w), int(h)
    msg.right_template = cal.right_template.tobytes()
    msg.left_template = cal.left_template.tobytes()
    return msg


def calibration_from_fields(msg: Any) -> Optional[Calibration]:
    """The Calibration a VisionCalibration message carries; None when it says uncalibrated."""
    if not msg.calibrated:
        return None
    h, w = int(msg.template_height), int(msg.template_width)

    def template(data: Any) -> np.ndarray:
        arr = np.frombuffer(bytes(bytearray(data)), np.uint8)
        if arr.size != h * w:
            raise ValueError(f'template of {arr.size} bytes, expected {h}x{w}')
        return arr.reshape(h, w).copy()

    geometry = HeadGeometry(float(msg.eye_distance) * 1e3, float(msg.pivot_distance) * 1e3,
                            str(msg.geometry_source) or 'assumed', int(msg.geometry_frames),
                            tuple(float(np.degrees(t)) for t in msg.turn),
                            float(msg.geometry_residual_px))
    return Calibration(np.array(msg.right_eye_px, float), np.array(msg.left_eye_px, float),
                       np.array(msg.camera_matrix, float).reshape(3, 3),
                       template(msg.right_template), template(msg.left_template), geometry,
                       tuple(float(s) for s in msg.neutral_stamps))
