"""Head yaw β_p from the two eye centroids (paper §2.1.1).

Two estimators live here:

* :func:`beta_paper` — Eq. 20-21 exactly as printed: the eyes rotate about a centre in their own
  plane on the optical axis, and the 4x4 system is solved for sin/cos(β_p+φ), d·cos φ, d·sin φ.
  sin(β_p+φ) comes only from the two vertical image coordinates (the perspective depth difference
  of the eyes, ~1 px at 20° with f = 300 px), and the matrix is singular when the eyes are level
  with the principal point — the usual webcam framing. See the conditioning test.
* :class:`YawEstimator` — the well-conditioned default: the same pinhole model (Eq. 12-14) with
  the rotation centre ``pivot_behind_mm`` behind the eye plane (a head turns about the neck), the
  user's calibrated neutral eye positions, and all four image equations solved by least squares
  for (β_p, pitch α, depth shift) with the neck pivot fixed relative to the camera (a seated user).
  The eye midpoint then moves sideways by r·sin β_p, the
  strongest cue in the image, and the focal length nearly cancels (β depends on IPD / r).
"""
from __future__ import annotations

import dataclasses
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .errors import VisionError


def eq20_system(right_px: np.ndarray, left_px: np.ndarray, k: np.ndarray,
                eyes_mm: Tuple[float, float, float, float]) -> Tuple[np.ndarray, np.ndarray]:
    """The 4x4 matrix A and right side b of Eq. 20 (unknowns sin, cos(β_p+φ), d cos φ, d sin φ)."""
    x1, y1 = float(right_px[0]), float(right_px[1])
    x2, y2 = float(left_px[0]), float(left_px[1])
    fx, fy, x0, y0 = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    big_x1, big_y1, big_x2, big_y2 = eyes_mm
    a = np.array([
        [big_x1 * (x1 - x0), -fx * big_x1, x1 - x0, fx],
        [big_x1 * (y1 - y0), 0.0, y1 - y0, 0.0],
        [big_x2 * (x2 - x0), -fx * big_x2, x2 - x0, fx],
        [big_x2 * (y2 - y0), 0.0, y2 - y0, 0.0]])
    b = np.array([0.0, -fy * big_y1, 0.0, -fy * big_y2])
    return a, b


def beta_paper(right_px: np.ndarray, left_px: np.ndarray, k: np.ndarray,
               eyes_mm: Tuple[float, float, float, float] = (-31.5, 15.0, 31.5, 15.0)
               ) -> Tuple[float, float, float]:
    """β_p, φ (rad) and d (mm) by Eq. 20-21; NaNs when the system is singular.

    ``eyes_mm`` = (X1, Y1, X2, Y2): right-eye and left-eye coordinates in the paper's frame
    (X right, Y up, from the rotation centre on the optical axis), default 63 mm apart, 15 mm above
    the axis. The sin/cos(β_p+φ) of Eq. 21 are the solution of Eq. 20 (the printed d·sin φ has a
    typo, x1 for x2 in its second term), so the 4x4 system is solved directly.
    """
    a, b = eq20_system(right_px, left_px, k, eyes_mm)
    if abs(np.linalg.det(a)) < 1e-9 * max(1.0, np.abs(a).max() ** 4):
        return float('nan'), float('nan'), float('nan')
    s, c, dcos, dsin = np.linalg.solve(a, b)           # Eq. 21
    phi = float(np.arctan2(dsin, dcos))
    return float(np.arctan2(s, c) - phi), phi, float(np.hypot(dcos, dsin))


def head_rotation(alpha: float, beta: float, gamma: float = 0.0) -> np.ndarray:
    """Rotation (camera frame) of a head at pitch alpha, yaw beta, roll gamma (rad).

    R_β R_α of Eq. 5, then the roll about the head's forward axis (camera -Z). Camera x right,
    y down, z forward; β > 0 to the user's left, α > 0 forward. The one rotation the renderer,
    β_p and the optical-flow solver share, arguments in HeadAngles' order.
    """
    cb, sb = np.cos(beta), np.sin(beta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    r_beta = np.array([[cb, 0.0, -sb], [0.0, 1.0, 0.0], [sb, 0.0, cb]])
    r_alpha = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    cg, sg = np.cos(-gamma), np.sin(-gamma)
    r_gamma = np.array([[cg, -sg, 0.0], [sg, cg, 0.0], [0.0, 0.0, 1.0]])
    return r_beta @ r_alpha @ r_gamma


def head_rotations(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """:func:`head_rotation` without roll for arrays of angles, shape (N, 3, 3)."""
    cb, sb = np.cos(beta), np.sin(beta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    r = np.empty((len(cb), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 0, 2] = cb, -sb * sa, -sb * ca
    r[:, 1, 0], r[:, 1, 1], r[:, 1, 2] = 0.0, ca, -sa
    r[:, 2, 0], r[:, 2, 1], r[:, 2, 2] = sb, cb * sa, cb * ca
    return r


def neutral_eyes(right_px: np.ndarray, left_px: np.ndarray, k: np.ndarray,
                 eye_distance: float) -> np.ndarray:
    """Camera-frame eyes (2, 3) of the neutral pose (Eq. 12-14 inverted at β_p = 0).

    Both rays are cut at the depth where they are ``eye_distance`` apart; row 0 the right eye.
    """
    rays = np.linalg.solve(np.asarray(k, float),
                           np.array([[*right_px, 1.0], [*left_px, 1.0]]).T).T
    spread = float(np.linalg.norm(rays[1] - rays[0]))
    if not np.isfinite(spread) or spread < 1e-6 or rays[1, 0] <= rays[0, 0]:
        raise VisionError('neutral eyes must be distinct, right eye on the image left')
    return rays * (eye_distance / spread)


def eye_projection(eyes_rel: np.ndarray, pivot: np.ndarray, beta: np.ndarray,
                   alpha: np.ndarray, tz: Optional[np.ndarray] = None) -> np.ndarray:
    """Eq. 17-18: normalised image coordinates (N, 4: x_r, y_r, x_l, y_l) of the two eyes.

    ``eyes_rel`` (2, 3) are the eyes relative to the rotation centre ``pivot`` (camera frame),
    turned by R_β R_α about it; ``tz`` shifts the head along the optical axis.
    """
    beta, alpha = np.atleast_1d(beta).astype(float), np.atleast_1d(alpha).astype(float)
    pts = eyes_rel @ head_rotations(alpha, beta).transpose(0, 2, 1) + pivot
    if tz is not None:
        pts[..., 2] += np.atleast_1d(tz)[:, None]
    return (pts[..., :2] / pts[..., 2:3]).reshape(len(beta), 4)


def eye_pixels_and_jacobian(eyes_rel: Sequence[Sequence[float]], pivot: Sequence[float],
                            k: np.ndarray, beta: float, alpha: float, tz: float
                            ) -> Tuple[List[float], List[List[float]]]:
    """Eq. 17-18 at one pose: the eyes' pixels (x_r, y_r, x_l, y_l) and their (4, 3) Jacobian.

    The derivatives in β, α and Δz are analytic, and the arithmetic is on Python floats: for two
    points numpy's per-call overhead is some 30 times the arithmetic, and the per-frame fit with
    a finite-difference Jacobian took a quarter of the template path's frame time at 320x240.
    Same rotation as :func:`head_rotations` (R_β R_α, no roll).
    """
    cb, sb, ca, sa = math.cos(beta), math.sin(beta), math.cos(alpha), math.sin(alpha)
    fx, fy, cx, cy = float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2])
    pixels: List[float] = []
    jac: List[List[float]] = []
    for ex, ey, ez in eyes_rel:
        y_a, z_a = ca * ey - sa * ez, sa * ey + ca * ez          # R_α e
        x = cb * ex - sb * z_a + pivot[0]                         # R_β R_α e + pivot
        y = y_a + pivot[1]
        z = sb * ex + cb * z_a + pivot[2] + tz
        xb, zb = -sb * ex - cb * z_a, cb * ex - sb * z_a          # ∂/∂β (y does not change)
        xa, ya, za = -sb * y_a, -z_a, cb * y_a                    # ∂/∂α
        u, v = x / z, y / z
        pixels += [fx * u + cx, fy * v + cy]
        jac.append([fx * (xb - u * zb) / z, fx * (xa - u * za) / z, -fx * u / z])
        jac.append([-fy * v * zb / z, fy * (ya - v * za) / z, -fy * v / z])
    return pixels, jac


_TIKHONOV = 1e-12 * np.eye(3)   # keeps the normal equations solvable at a degenerate pose
_ANGLE_BOUND = 1.2   # rad: the fit's β and α are clipped here (68.75 deg, past any neck)


@dataclasses.dataclass(frozen=True)
class YawResult:
    """β_p (rad), its variance (rad²), the pitch α (rad) of the same fit, the residual (px RMS)."""

    beta: float
    variance: float
    residual_px: float
    alpha: float = float('nan')


class YawEstimator:
    """Calibrated least-squares β_p from two eye centroids (all four equations of Eq. 19).

    Args:
        eye_distance_mm: inter-pupillary distance that fixes the scale (63 mm average adult).
        pivot_behind_mm: rotation centre behind the eye plane (neck axis, ~100 mm).
        pixel_sigma: assumed eye-centroid noise (px) for the reported variance.
    """

    def __init__(self, eye_distance_mm: float = 63.0, pivot_behind_mm: float = 100.0,
                 pixel_sigma: float = 0.5) -> None:
        if eye_distance_mm <= 0 or pivot_behind_mm < 0 or pixel_sigma <= 0:
            raise VisionError('eye_distance_mm > 0, pivot_behind_mm >= 0, pixel_sigma > 0 required')
        self.eye_distance_mm = eye_distance_mm
        self.pivot_behind_mm = pivot_behind_mm
        self.pixel_sigma = pixel_sigma
        self._k: Optional[np.ndarray] = None
        self._pivot: Tuple[float, ...] = (0.0, 0.0, 0.0)
        self._eyes_rel: List[Tuple[float, ...]] = []    # floats: see eye_pixels_and_jacobian
        self._last = np.zeros(3)

    @property
    def calibrated(self) -> bool:
        return self._k is not None

    def calibrate(self, right_px: np.ndarray, left_px: np.ndarray, k: np.ndarray) -> None:
        """Take the neutral pose (β_p = 0): eye depth from the IPD, pivot behind their midpoint."""
        k = np.asarray(k, float)
        eyes = neutral_eyes(right_px, left_px, k, self.eye_distance_mm)
        pivot = eyes.mean(axis=0) + np.array([0.0, 0.0, self.pivot_behind_mm])
        self._pivot = tuple(map(float, pivot))
        self._eyes_rel = [tuple(map(float, e)) for e in eyes - pivot]
        self._k = k
        self._last = np.zeros(3)

    def restart(self) -> None:
        """Start the next fit from the neutral pose, not from the last fit.

        The warm start follows a tracked head; after a rejected estimate or a lost face it can
        sit in a wrong minimum (a head that slid out sideways fits as a 70 deg turn), and every
        later fit started there stays in it.
        """
        self._last = np.zeros(3)

    @property
    def last_beta(self) -> float:
        """β (rad) of the last fit kept as a start (0 after a restart): the pose just seen."""
        return float(self._last[0])

    def set_intrinsics(self, k: np.ndarray) -> None:
        """Use new intrinsics without recalibrating (only if the camera really changed)."""
        self._k = np.asarray(k, float)

    def _pixels_and_jacobian(self, params: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        pixels, jac = eye_pixels_and_jacobian(self._eyes_rel, self._pivot, self._k,
                                              float(params[0]), float(params[1]), float(params[2]))
        return np.array(pixels), np.array(jac)

    def estimate(self, right_px: np.ndarray, left_px: np.ndarray) -> YawResult:
        """Gauss-Newton fit of (β_p, α, Δz) to the four eye coordinates (pivot fixed in x, y)."""
        if self._k is None:
            raise VisionError('YawEstimator.estimate before calibrate')
        obs = np.array([*right_px, *left_px], float)
        params = self._last.copy()
        for _ in range(8):
            pred, jac = self._pixels_and_jacobian(params)
            delta = np.linalg.solve(jac.T @ jac + _TIKHONOV, jac.T @ (obs - pred))
            params = params + delta
            params[:2] = np.clip(params[:2], -_ANGLE_BOUND, _ANGLE_BOUND)
            if abs(delta[0]) < 1e-6:
                break
        pred, jac = self._pixels_and_jacobian(params)
        res = obs - pred
        cov = np.linalg.pinv(jac.T @ jac) * self.pixel_sigma ** 2
        # a fit pinned at the clip bounds is no start for the next frame
        self._last = params.copy() if np.all(np.abs(params[:2]) < _ANGLE_BOUND) else np.zeros(3)
        return YawResult(float(params[0]), float(cov[0, 0]), float(np.sqrt(np.mean(res ** 2))),
                         float(params[1]))
