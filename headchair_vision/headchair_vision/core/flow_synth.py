"""Synthetic motion fields of a rigid head with known rotation, for tests and benchmarks.

A head is a cloud of 3-D points (mm, head frame = camera frame at neutral pose) placed in front of
a pivot; it is posed by ``head_rotation`` about that pivot and projected by a pinhole camera. The
image displacement between two poses is the ground-truth flow for the motion-field solver.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from headchair_vision.core.homography import head_rotation

__all__ = ['SyntheticHead', 'face_patch_points', 'project_head', 'render_plane']


class SyntheticHead(NamedTuple):
    """A head model: points relative to the eye midpoint (mm) and where it sits.

    points_mm: (N, 3) points, camera axes, relative to the eye midpoint at neutral pose.
    pivot_mm: pivot position in the camera frame (mm).
    pivot_back_mm: distance from the eye midpoint back to the pivot (mm).
    """

    points_mm: np.ndarray
    pivot_mm: np.ndarray
    pivot_back_mm: float


def face_patch_points(n: int, half_width_mm: float = 80.0, depth_relief_mm: float = 0.0,
                      eye_midpoint_mm: tuple[float, float, float] = (0.0, 0.0, 600.0),
                      pivot_back_mm: float = 100.0, seed: int = 0) -> SyntheticHead:
    """Random points on a face-sized patch (optionally with depth relief) in front of a pivot."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-half_width_mm, half_width_mm, size=(n, 2))
    z = -depth_relief_mm * (1.0 - (xy[:, 0] / half_width_mm) ** 2) if depth_relief_mm else 0.0
    pts = np.column_stack([xy, np.broadcast_to(z, (n,))])
    eye = np.asarray(eye_midpoint_mm, dtype=np.float64)
    return SyntheticHead(pts, eye + np.array([0.0, 0.0, pivot_back_mm]), pivot_back_mm)


def project_head(head: SyntheticHead, alpha: float, beta: float, gamma: float, f: float,
                 slide_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Image points (px, relative to the principal point) of the head at a pose (rad) and slide."""
    rel = head.points_mm - np.array([0.0, 0.0, head.pivot_back_mm])  # relative to pivot
    world = rel @ head_rotation(alpha, beta, gamma).T + head.pivot_mm + np.asarray(slide_mm)
    return f * world[:, :2] / world[:, 2:3]


def render_plane(texture: np.ndarray, head: SyntheticHead, alpha: float, beta: float,
                 gamma: float, f: float, size: tuple[int, int], width_mm: float = 160.0,
                 slide_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Warp ``texture`` as a planar face ``width_mm`` wide, centred on the eye midpoint.

    ``size`` is (width, height) px; the principal point is the image centre. This is the exact
    perspective image of the plane, so its flow has the x^2/f and xy/f terms the solver models.
    """
    import cv2

    th, tw = texture.shape[:2]
    half_w, half_h = width_mm / 2.0, width_mm * th / tw / 2.0
    corners = np.array([[-half_w, -half_h, 0.0], [half_w, -half_h, 0.0],
                        [half_w, half_h, 0.0], [-half_w, half_h, 0.0]])
    plane = SyntheticHead(corners, head.pivot_mm, head.pivot_back_mm)
    dst = project_head(plane, alpha, beta, gamma, f, slide_mm) + np.array(size) / 2.0
    src = np.array([[0, 0], [tw, 0], [tw, th], [0, th]], dtype=np.float32)
    h = cv2.getPerspectiveTransform(src, dst.astype(np.float32))
    return cv2.warpPerspective(texture, h, size, flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
