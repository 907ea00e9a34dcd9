"""Head rotation from the image motion field of the face (paper section 2.2.1, Eq. 22-27).

Coordinates are image pixels relative to the principal point (x right, y down), the focal length
``f`` is in pixels and depths are in millimetres. The paper writes the motion of the scene relative
to the camera, ``V = -T - omega_f x P`` (Eq. 22); a head rotating by ``omega`` about a fixed pivot
``C`` has ``omega_f = -omega`` and ``T = C x omega_f``: its translation follows from its rotation.
That is the default model here (``solve_pivot``): the free six-parameter least squares of Eq. 27
(``solve_free``) cannot tell a head turn from a sideways slide on a face-sized patch (its columns
t_x/beta_f and t_y/alpha_f differ only by x^2/f and xy/f; see ``condition_number``).

Angles returned by ``to_head_angles`` follow the project convention (REP 103 head frame): alpha > 0
head tilts forward (rotation about camera +X), beta > 0 head turns to the user's own left
(about camera -Y), gamma about the head's forward axis (camera -Z).
"""
from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from .homography import head_rotation

__all__ = [
    'MotionSolution', 'motion_field_matrix', 'pivot_map', 'condition_number', 'solve_free',
    'solve_pivot', 'to_head_angles', 'pivot_from_face', 'plane_depths',
]


class MotionSolution(NamedTuple):
    """One frame's rigid motion estimate.

    omega_f: paper angles (alpha_f, beta_f, gamma_f) of this frame, rad, shape (3,).
    translation: paper (t_x, t_y, t_z) = T / Z, shape (3,).
    covariance: covariance of omega_f from the weighted residual, rad^2, shape (3, 3).
    weights: final robust weight per point, shape (N,).
    rms_px: weighted RMS residual of the flow (px).
    """

    omega_f: np.ndarray
    translation: np.ndarray
    covariance: np.ndarray
    weights: np.ndarray
    rms_px: float


def motion_field_matrix(x: np.ndarray, y: np.ndarray, f: float) -> np.ndarray:
    """Stack both rows of Eq. 26 for every point: A with shape (2N, 6), rows u0, v0, u1, v1, ..."""
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    n = x.size
    a = np.zeros((2 * n, 6))
    # Eq. 26, first row: [-f, 0, x, xy/f, -(f^2 + x^2)/f, y]
    a[0::2, 0] = -f
    a[0::2, 2] = x
    a[0::2, 3] = x * y / f
    a[0::2, 4] = -(f * f + x * x) / f
    a[0::2, 5] = y
    # Eq. 26, second row: [0, -f, y, (f^2 + y^2)/f, -xy/f, -x]
    a[1::2, 1] = -f
    a[1::2, 2] = y
    a[1::2, 3] = (f * f + y * y) / f
    a[1::2, 4] = -x * y / f
    a[1::2, 5] = -x
    return a


def pivot_map(pivot_mm: np.ndarray, depth_mm: float) -> np.ndarray:
    """Phi = M omega_f for a rotation about ``pivot_mm`` (camera frame): t = (C x omega_f) / Z."""
    return np.vstack([_skew(pivot_mm) / float(depth_mm), np.eye(3)])


def _skew(c: np.ndarray) -> np.ndarray:
    cx, cy, cz = np.asarray(c, dtype=np.float64)
    return np.array([[0.0, -cz, cy], [cz, 0.0, -cx], [-cy, cx, 0.0]])  # [C]x


def plane_depths(x: np.ndarray, y: np.ndarray, f: float, face_mm: np.ndarray,
                 alpha: float, beta: float) -> np.ndarray:
    """Depth (mm) of each pixel's ray on the face plane through ``face_mm`` at pose (alpha, beta).

    Eq. 24 divides the translation by each point's own Z; a turned face is not fronto-parallel,
    and a single Z biases a 1 deg step at 20 deg of yaw by ~2 %.
    """
    n = head_rotation(alpha, beta, 0.0) @ np.array([0.0, 0.0, 1.0])
    rays = np.column_stack([np.asarray(x, float) / f, np.asarray(y, float) / f, np.ones(len(x))])
    denom = rays @ n
    depth = float(n @ np.asarray(face_mm, float)) / np.where(np.abs(denom) < 1e-6, 1e-6, denom)
    return np.clip(depth, 0.5 * face_mm[2], 2.0 * face_mm[2])


def condition_number(a: np.ndarray) -> float:
    """2-norm condition number of a design matrix, after scaling its columns to unit norm."""
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0] = 1.0
    return float(np.linalg.cond(a / norms))


def _flow_vector(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    b = np.empty(2 * np.asarray(u).size)
    b[0::2] = np.asarray(u, dtype=np.float64).ravel()
    b[1::2] = np.asarray(v, dtype=np.float64).ravel()
    return b


def _irls(j: np.ndarray, b: np.ndarray, iterations: int, huber_k: float,
          prior: Optional[np.ndarray] = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Huber-weighted least squares; a point's weight is shared by its u and v rows.

    Why Huber IRLS: after the forward-backward check the remaining outliers are points that moved
    non-rigidly (eyelids, mouth) or sit on the background inside the ellipse; a Huber weight bounds
    their influence without a hard threshold that would flip points in and out from frame to frame.
    ``prior`` rows (right-hand side 0, unit weight) implement a ridge on some unknowns. Solved by
    the normal equations (at most 6 unknowns, column-scaled so the conditioning stays visible).
    """
    n = b.size // 2
    m = j.shape[1]
    pp = np.zeros((m, m)) if prior is None else prior.T @ prior
    w = np.ones(n)
    sol = np.zeros(m)
    normal = np.eye(m)
    for it in range(max(1, iterations)):
        w2 = np.repeat(w, 2)
        jw = j * w2[:, None]
        normal = j.T @ jw + pp
        sol = np.linalg.solve(normal, jw.T @ b)
        res = (b - j @ sol).reshape(n, 2)
        r = np.sqrt(res[:, 0] ** 2 + res[:, 1] ** 2)
        med = float(np.partition(r, n // 2)[n // 2])  # (upper) median, 3x faster than np.median
        thr = huber_k * max(1.4826 * med, 0.05)  # px; floor = LK sub-pixel noise
        w = np.minimum(1.0, thr / np.maximum(r, 1e-12))
    res2 = (b - j @ sol) ** 2
    ssr = float(np.repeat(w, 2) @ res2)
    s2 = ssr / max(b.size - m + (0 if prior is None else prior.shape[0]), 1)
    try:
        cov = s2 * np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        cov = np.full((m, m), np.inf)
    rms = float(np.sqrt(ssr / max(2.0 * float(w.sum()), 1e-12)))
    return sol, cov, w, rms


def solve_free(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray, f: float,
               iterations: int = 3, huber_k: float = 1.345) -> MotionSolution:
    """Eq. 27 as written: least squares for (t_x, t_y, t_z, alpha_f, beta_f, gamma_f)."""
    a = motion_field_matrix(x, y, f)
    sol, cov, w, rms = _irls(a, _flow_vector(u, v), iterations, huber_k)
    return MotionSolution(sol[3:], sol[:3], cov[3:, 3:], w, rms)


def solve_pivot(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray, f: float,
                pivot_mm: np.ndarray, depth_mm: float | np.ndarray,
                slide_ridge: Optional[float] = None,
                iterations: int = 3, huber_k: float = 1.345) -> MotionSolution:
    """Rotation about a pivot behind the face (Eq. 26 with Phi = M omega_f), optionally a slide.

    ``depth_mm`` is one depth for all points or one per point (``plane_depths``).
    ``slide_ridge`` (None = no slide term) adds a free translation with a ridge prior of that
    weight (px^2 per unit t^2), so that a large, consistent slide can be absorbed while a turn,
    whose x^2/f and xy/f terms are the only difference, keeps being read as a turn.
    """
    a = motion_field_matrix(x, y, f)
    inv_z = np.repeat(1.0 / np.broadcast_to(np.asarray(depth_mm, float), np.asarray(x).shape), 2)
    # t_i = (C x omega_f) / Z_i per point (Eq. 24 with each point's own depth).
    j = (a[:, :3] * inv_z[:, None]) @ _skew(pivot_mm) + a[:, 3:]
    b = _flow_vector(u, v)
    t_mean = _skew(pivot_mm) * float(np.mean(inv_z))
    if slide_ridge is None:
        sol, cov, w, rms = _irls(j, b, iterations, huber_k)
        return MotionSolution(sol, t_mean @ sol, cov, w, rms)
    # Unknowns (omega_f, tau): Phi = M omega_f + [I; 0] tau, ridge rows sqrt(ridge) * tau = 0.
    jt = np.hstack([j, a[:, :3]])
    prior = np.hstack([np.zeros((3, 3)), np.sqrt(slide_ridge) * np.eye(3)])
    sol, cov, w, rms = _irls(jt, b, iterations, huber_k, prior)
    return MotionSolution(sol[:3], t_mean @ sol[:3] + sol[3:], cov[:3, :3], w, rms)


def to_head_angles(omega_f: np.ndarray) -> np.ndarray:
    """Paper (alpha_f, beta_f, gamma_f) of the camera-relative motion -> head (alpha, beta, gamma).

    The head rotates by -omega_f; alpha is about camera +X, beta about -Y, gamma about -Z.
    """
    o = np.asarray(omega_f, dtype=np.float64)
    return np.array([-o[0], o[1], o[2]])


def pivot_from_face(face_xy: np.ndarray, depth_mm: float, f: float, pivot_back_mm: float,
                    alpha: float = 0.0, beta: float = 0.0) -> np.ndarray:
    """Pivot (camera frame, mm) ``pivot_back_mm`` behind a face point seen at ``face_xy`` (px).

    The face point is back-projected at ``depth_mm``; the pivot lies behind it along the head's
    current backward axis (so a head already turned by beta keeps a fixed neck position).
    """
    x, y = float(face_xy[0]), float(face_xy[1])
    face = np.array([x * depth_mm / f, y * depth_mm / f, float(depth_mm)])
    back = head_rotation(alpha, beta, 0.0) @ np.array([0.0, 0.0, 1.0])
    return face + pivot_back_mm * back
