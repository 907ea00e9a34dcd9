"""ROS message <-> core types for headchair_vision (no cv_bridge: it is not on PyPI).

Image decoding validates everything a publisher can get wrong (encoding, step, length, zero size)
and raises :class:`FrameError` with the reason, so vision_node can log it and publish an invalid
pose instead of crashing or guessing.
"""
from __future__ import annotations

import math
from typing import Optional

import cv2
import numpy as np
from headchair_msgs.msg import EyeState, FaceFeatures, HeadAngles
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from .core.errors import FrameError
from .core.flow_processor import FlowResult
from .core.pipeline import FrameResult
from .core.sources import Intrinsics
from .core.tracking import EyeStatus

_CHANNELS = {'bgr8': 3, 'rgb8': 3, 'mono8': 1}
NAN = float('nan')


def image_to_bgr(msg: Image) -> np.ndarray:
    """Decode a bgr8/rgb8/mono8 Image to an HxWx3 BGR uint8 array (copy); FrameError otherwise."""
    enc = msg.encoding.lower()
    if enc not in _CHANNELS:
        raise FrameError(f'unsupported encoding {msg.encoding!r} (accepted: bgr8, rgb8, mono8)')
    h, w, c = int(msg.height), int(msg.width), _CHANNELS[enc]
    if h == 0 or w == 0:
        raise FrameError(f'zero-size image {w}x{h}')
    if msg.step < w * c:
        raise FrameError(f'step {msg.step} < width*channels {w * c} for {enc}')
    if len(msg.data) < msg.step * h:
        raise FrameError(f'truncated image: {len(msg.data)} bytes, expected {msg.step * h}')
    buf = np.frombuffer(msg.data, np.uint8, count=msg.step * h).reshape(h, msg.step)
    arr = buf[:, :w * c].reshape(h, w, c)
    if enc == 'bgr8':
        return np.ascontiguousarray(arr)
    if enc == 'rgb8':
        return cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
    return cv2.cvtColor(arr, cv2.COLOR_GRAY2BGR)


def bgr_to_image(frame: np.ndarray, header: Header) -> Image:
    """HxWx3 uint8 BGR array -> bgr8 Image (``tobytes``: assigning the array is ~1000x slower)."""
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f'expected HxWx3 uint8, got {frame.dtype} {frame.shape}')
    msg = Image()
    msg.header = header
    msg.height, msg.width = int(frame.shape[0]), int(frame.shape[1])
    msg.encoding = 'bgr8'
    msg.is_bigendian = 0
    msg.step = int(frame.shape[1] * 3)
    msg.data = np.ascontiguousarray(frame).tobytes()
    return msg


def intrinsics_to_camera_info(intr: Intrinsics, header: Header) -> CameraInfo:
    """Intrinsics -> CameraInfo (K, D, identity R, P = [K | 0])."""
    msg = CameraInfo()
    msg.header = header
    msg.width, msg.height = intr.width, intr.height
    msg.distortion_model = intr.distortion_model
    msg.d = [float(v) for v in intr.d]
    msg.k = [float(v) for v in intr.k.ravel()]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    p = np.zeros((3, 4))
    p[:, :3] = intr.k
    msg.p = [float(v) for v in p.ravel()]
    return msg


def camera_info_to_k(msg: CameraInfo) -> Optional[np.ndarray]:
    """3x3 K from CameraInfo, or None when it is unset (all zeros) or not finite."""
    k = np.array(msg.k, float).reshape(3, 3)
    if not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
        return None
    return k


def _eye(pos: Optional[np.ndarray], status: EyeStatus) -> EyeState:
    e = EyeState()
    if pos is None:
        e.x, e.y, e.state = NAN, NAN, EyeState.STATE_LOST
    else:
        e.x, e.y, e.state = float(pos[0]), float(pos[1]), int(status)
    return e


def result_to_features(res: FrameResult, header: Header) -> FaceFeatures:
    """FrameResult -> FaceFeatures (NaN ellipse without a face)."""
    msg = FaceFeatures()
    msg.header = header
    msg.face_found = bool(res.face_found)
    msg.localizer = int(res.localizer)
    e = res.ellipse if res.face_found else None
    msg.ellipse_cx, msg.ellipse_cy = (e.cx, e.cy) if e else (NAN, NAN)
    msg.ellipse_l1, msg.ellipse_l2 = (e.l1, e.l2) if e else (NAN, NAN)
    msg.ellipse_orientation = e.angle if e else NAN
    msg.right_eye = _eye(res.right_eye, res.right_status)
    msg.left_eye = _eye(res.left_eye, res.left_status)
    msg.num_corners = int(len(res.corners))
    return msg


def homography_angles(header: Header, beta: float = NAN, beta_variance: float = NAN,
                      alpha: float = NAN) -> HeadAngles:
    """HeadAngles(source=SOURCE_HOMOGRAPHY): β_p and the eye fit's absolute pitch α.

    An angle is invalid (NaN) unless finite. α shares β_p's variance (same fit, same
    eye-centroid noise).
    """
    msg = HeadAngles()
    msg.header = header
    msg.source = HeadAngles.SOURCE_HOMOGRAPHY
    valid = math.isfinite(beta) and math.isfinite(beta_variance)
    msg.beta = float(beta) if valid else NAN
    msg.beta_variance = float(beta_variance) if valid else NAN
    msg.beta_valid = valid
    a_valid = valid and math.isfinite(alpha)
    msg.alpha = float(alpha) if a_valid else NAN
    msg.alpha_variance = float(beta_variance) if a_valid else NAN
    msg.alpha_valid = a_valid
    msg.gamma = msg.gamma_variance = NAN
    msg.gamma_valid = False
    return msg


def result_to_head_angles(res: FrameResult, header: Header) -> HeadAngles:
    """β_p (and α_p) of a FrameResult; invalid unless face and both eyes were found this frame."""
    if not res.valid:
        return homography_angles(header)
    return homography_angles(header, res.beta_p, res.beta_variance, res.alpha_p)


def flow_to_head_angles(flow: Optional[FlowResult], header: Header) -> HeadAngles:
    """α_f, β_f, γ_f (source=SOURCE_OPTICAL_FLOW) with variances; NaN where not valid this frame.

    ``flow`` None (frame rejected before any processing) gives an all-invalid message.
    """
    msg = HeadAngles()
    msg.header = header
    msg.source = HeadAngles.SOURCE_OPTICAL_FLOW
    for i, name in enumerate(('alpha', 'beta', 'gamma')):
        ok = flow is not None and bool(flow.valid[i])
        value = (flow.alpha, flow.beta, flow.gamma)[i] if flow is not None else NAN
        ok = ok and math.isfinite(value)
        setattr(msg, name, float(value) if ok else NAN)
        setattr(msg, f'{name}_variance', float(flow.variance[i]) if ok and flow else NAN)
        setattr(msg, f'{name}_valid', ok)
    return msg
