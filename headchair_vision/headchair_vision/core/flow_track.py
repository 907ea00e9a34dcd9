"""Sparse optical flow at the face's corner points: pyramidal Lucas-Kanade, forward-backward check.

The paper (section 2.2, its ref. [34]) asks for a *robust* flow. Here robustness comes in two
layers: (1) every point is tracked forward and back again and dropped when it does not return to
within ``fb_max_px`` (a track that slid along an edge, crossed an occlusion or jumped to a
similar-looking patch fails this test, while a correct one returns to within ~0.1 px); (2) the
survivors are weighted by a Huber IRLS in the motion-field solver (``flow_field``), which bounds the
influence of points that move non-rigidly. No temporal smoothing is done here: the Kalman fusion
downstream smooths, and smoothing twice would only add lag.

Only a crop around the points (plus the LK window and the pyramid's reach) is processed, so the
cost depends on the face size, not the frame size.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from headchair_vision.core.errors import FrameError

__all__ = ['FlowTrackConfig', 'PointFlow', 'track_points']


@dataclass(frozen=True)
class FlowTrackConfig:
    """Lucas-Kanade settings.

    win_px: LK window side (px, odd). max_level: pyramid levels above the base (0 = none).
        11 px and one level follow ~10 px per frame (a 10 deg/frame turn at f = 300 px moves the
        face ~9 px) at half the cost of 15 px / two levels (measured 0.24 vs 0.44 ms, 50 points).
    fb_max_px: forward-backward error above which a point is rejected (px).
    max_iterations / epsilon: LK stopping criteria.
    """

    win_px: int = 11
    max_level: int = 1
    fb_max_px: float = 0.5
    max_iterations: int = 10
    epsilon: float = 0.03

    def __post_init__(self) -> None:
        if self.win_px < 5 or self.win_px % 2 == 0:
            raise ValueError(f'win_px must be odd and >= 5, got {self.win_px}')
        if not 0 <= self.max_level <= 5:
            raise ValueError(f'max_level must be in 0..5, got {self.max_level}')
        if self.fb_max_px <= 0:
            raise ValueError(f'fb_max_px must be > 0, got {self.fb_max_px}')


class PointFlow(NamedTuple):
    """Tracked points (full-image px): p0 (N, 2) in the previous frame, p1 (N, 2) in this one."""

    p0: np.ndarray
    p1: np.ndarray
    fb_error_px: np.ndarray
    num_input: int


def _crop_box(points: np.ndarray, shape: tuple[int, int], margin: int) -> tuple[int, int, int, int]:
    h, w = shape
    x0 = max(int(np.floor(points[:, 0].min())) - margin, 0)
    y0 = max(int(np.floor(points[:, 1].min())) - margin, 0)
    x1 = min(int(np.ceil(points[:, 0].max())) + margin + 1, w)
    y1 = min(int(np.ceil(points[:, 1].max())) + margin + 1, h)
    return x0, y0, x1, y1


def track_points(prev_gray: np.ndarray, gray: np.ndarray, points: np.ndarray,
                 config: FlowTrackConfig = FlowTrackConfig(), max_motion_px: int = 24) -> PointFlow:
    """Track ``points`` (N, 2) from ``prev_gray`` to ``gray``; return the survivors.

    ``max_motion_px`` bounds the inter-frame motion the crop allows for (px at full resolution).
    """
    if prev_gray.ndim != 2 or gray.shape != prev_gray.shape or gray.dtype != np.uint8:
        raise FrameError(f'flow needs two uint8 grey frames of one size, got {prev_gray.shape} '
                         f'{prev_gray.dtype} and {gray.shape} {gray.dtype}')
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 2)
    empty = np.zeros((0, 2), np.float32)
    if pts.shape[0] == 0:
        return PointFlow(empty, empty, np.zeros(0, np.float32), 0)
    margin = config.win_px // 2 * (1 << config.max_level) + max_motion_px
    x0, y0, x1, y1 = _crop_box(pts, gray.shape, margin)
    a = np.ascontiguousarray(prev_gray[y0:y1, x0:x1])
    b = np.ascontiguousarray(gray[y0:y1, x0:x1])
    off = np.array([x0, y0], np.float32)
    p0 = (pts - off).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, config.max_iterations, config.epsilon)
    lk = dict(winSize=(config.win_px, config.win_px), maxLevel=config.max_level, criteria=crit)
    p1, st1, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, None, **lk)
    p0b, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, None, **lk)
    fb = np.linalg.norm((p0b - p0).reshape(-1, 2), axis=1)
    keep = (st1.ravel() == 1) & (st2.ravel() == 1) & (fb <= config.fb_max_px)
    return PointFlow(p0.reshape(-1, 2)[keep] + off, p1.reshape(-1, 2)[keep] + off,
                     fb[keep].astype(np.float32), int(pts.shape[0]))
