"""Absolute head pitch from the eye midpoint against the calibrated neutral pose (beyond the paper).

The paper uses only the relative alpha_f from the optical flow, which drifts. A head pitches about
the neck, a pivot ``pivot_back_mm`` behind the eyes, so a forward tilt alpha lowers the eye
midpoint by ``pivot_back_mm * sin(alpha)`` in the camera frame; against the midpoint's position
at the calibrated neutral pose that gives an absolute alpha:

    sin(alpha) = (Y - Y0) / pivot_back_mm,   Y = y * Z / f   (pinhole, y relative to the principal point)

with Z the calibrated eye depth (from the inter-pupillary distance at calibration). It is exact for
a head that keeps its neck still; leaning the whole torso forward reads as pitch too (the same
ambiguity as a slide for yaw). Its noise (eye centroids, ~0.3 px) is ~0.3 deg, so it anchors the
drift-free part of alpha while alpha_f supplies the fast part.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

__all__ = ['NeutralEyes', 'AbsolutePitch']


@dataclass(frozen=True)
class NeutralEyes:
    """Eye midpoint at the neutral pose: y relative to the principal point (px), depth (mm)."""

    mid_y_px: float
    depth_mm: float


class AbsolutePitch:
    """Pitch from the vertical eye-midpoint position; calibrate once at the neutral pose."""

    def __init__(self, pivot_back_mm: float = 100.0, ipd_mm: float = 63.0) -> None:
        if pivot_back_mm <= 0 or ipd_mm <= 0:
            raise ValueError(f'pivot_back_mm and ipd_mm must be > 0, got {pivot_back_mm}, {ipd_mm}')
        self.pivot_back_mm = float(pivot_back_mm)
        self.ipd_mm = float(ipd_mm)
        self.neutral: Optional[NeutralEyes] = None

    def eye_depth_mm(self, eye_distance_px: float, focal_px: float) -> float:
        """Depth of the eyes from their image distance (frontal pose): Z = f * IPD / d."""
        return focal_px * self.ipd_mm / max(eye_distance_px, 1e-6)

    def calibrate(self, mid_y_px: float, eye_distance_px: float, focal_px: float) -> NeutralEyes:
        """Store the neutral pose from a frontal frame (mid_y relative to the principal point)."""
        self.neutral = NeutralEyes(float(mid_y_px), self.eye_depth_mm(eye_distance_px, focal_px))
        return self.neutral

    def estimate(self, mid_y_px: float, focal_px: float) -> float:
        """Absolute pitch (rad, > 0 head forward); NaN before calibration or for a non-finite input."""
        if self.neutral is None or not math.isfinite(mid_y_px):
            return float('nan')
        z = self.neutral.depth_mm
        dy_mm = (mid_y_px - self.neutral.mid_y_px) * z / focal_px  # image y down = head forward
        return math.asin(max(-1.0, min(1.0, dy_mm / self.pivot_back_mm)))

    def variance(self, eye_noise_px: float, focal_px: float) -> float:
        """Variance (rad^2) of the estimate for a midpoint noise of ``eye_noise_px`` (px, 1 sigma)."""
        if self.neutral is None:
            return float('inf')
        return (eye_noise_px * self.neutral.depth_mm / focal_px / self.pivot_back_mm) ** 2
