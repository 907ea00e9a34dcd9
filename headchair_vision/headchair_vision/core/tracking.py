"""Per-eye constant-velocity Kalman filter (paper §2.1, step 3), built on filterpy.

State x = [u, v, du, dv] in px and px/frame. The paper's 2x2 Q = I is the covariance of the
acceleration input (px/frame²), mapped into the state by G = [½I, I]ᵀ; R = 5·I px². A measurement
outside the gate (Mahalanobis distance² of the innovation under S = HPHᵀ + R above ``gate``) or
outside the image is replaced by the prediction, as in the paper; after ``max_predicted``
predictions in a row the eye is LOST (no position at all), so nothing stale is ever reported.
One predicted frame by default: it bridges a single missed measurement, and the chair's stop
budget (docs/safety.md) has room for no more once the eyes are covered.
"""
from __future__ import annotations

import enum
from typing import Optional, Tuple

import numpy as np
from filterpy.kalman import KalmanFilter


class EyeStatus(enum.IntEnum):
    """Same values as headchair_msgs/EyeState."""

    LOST = 0
    MEASURED = 1
    PREDICTED = 2


class EyeKalman:
    """One eye's tracker. ``step(z)`` with z (2,) or None returns (position or None, status)."""

    def __init__(self, q: float = 1.0, r: float = 5.0, gate: float = 11.8,
                 max_predicted: int = 1, max_rejected: int = 3) -> None:
        if q <= 0 or r <= 0 or gate <= 0:
            raise ValueError('q, r and gate must be > 0')
        self.kf = KalmanFilter(dim_x=4, dim_z=2)
        self.kf.F = np.array([[1.0, 0, 1, 0], [0, 1.0, 0, 1], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
        self.kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
        g = np.array([[0.5, 0], [0, 0.5], [1.0, 0], [0, 1.0]])
        self.kf.Q = g @ (q * np.eye(2)) @ g.T        # Q_kalman = I (acceleration input)
        self.kf.R = r * np.eye(2)                    # R_kalman = 5 I
        self.gate = gate
        self.max_predicted = max_predicted
        self.max_rejected = max_rejected
        self.initialized = False
        self._predicted = 0
        self._rejected = 0

    def reset(self) -> None:
        """Forget the track (face lost)."""
        self.initialized = False
        self._predicted = self._rejected = 0

    def _start(self, z: np.ndarray) -> None:
        self.kf.x = np.array([[z[0]], [z[1]], [0.0], [0.0]])
        self.kf.P = np.diag([5.0, 5.0, 25.0, 25.0])
        self.initialized = True
        self._predicted = self._rejected = 0

    def predict_position(self) -> Optional[np.ndarray]:
        """Where the next measurement is expected (F x), without changing the state."""
        if not self.initialized:
            return None
        return (self.kf.F @ self.kf.x)[:2, 0]

    def mahalanobis2(self, z: np.ndarray) -> float:
        """Squared innovation distance yᵀ S⁻¹ y of ``z`` against the current prior."""
        y = np.asarray(z, float).reshape(2, 1) - self.kf.H @ self.kf.x
        s = self.kf.H @ self.kf.P @ self.kf.H.T + self.kf.R
        return float((y.T @ np.linalg.solve(s, y))[0, 0])

    def step(self, z: Optional[np.ndarray],
             bounds: Optional[Tuple[float, float]] = None,
             ) -> Tuple[Optional[np.ndarray], EyeStatus]:
        """Advance one frame with measurement ``z`` (px) or None; ``bounds`` = (width, height)."""
        if z is not None and bounds is not None:
            if not (0 <= z[0] < bounds[0] and 0 <= z[1] < bounds[1]):
                z = None
        if not self.initialized:
            if z is None:
                return None, EyeStatus.LOST
            self._start(np.asarray(z, float))
            return self.kf.x[:2, 0].copy(), EyeStatus.MEASURED
        self.kf.predict()
        if z is not None and self.mahalanobis2(z) > self.gate:
            self._rejected += 1
            if self._rejected >= self.max_rejected:     # consistently elsewhere: re-acquire
                self._start(np.asarray(z, float))
                return self.kf.x[:2, 0].copy(), EyeStatus.MEASURED
            z = None
        if z is None:
            self._predicted += 1
            self.kf.update(None)
            if self._predicted > self.max_predicted:
                self.reset()
                return None, EyeStatus.LOST
            return self.kf.x[:2, 0].copy(), EyeStatus.PREDICTED
        self._predicted = self._rejected = 0
        self.kf.update(np.asarray(z, float).reshape(2, 1))
        return self.kf.x[:2, 0].copy(), EyeStatus.MEASURED
