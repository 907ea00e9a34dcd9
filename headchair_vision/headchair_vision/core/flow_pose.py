"""Optical-flow head pose over time: per-frame rotations summed into angles, drift control.

Per frame: track the previous frame's face points (``flow_track``), solve the motion field for the
rotation about a pivot behind the face (``flow_field.solve_pivot``, Eq. 26-27, batch per frame) and
add it to the running angles. Batch per frame rather than the paper's recursive least squares: the
unknowns change completely from frame to frame (they are this frame's rotation), so an RLS either
forgets each frame (= batch) or mixes frames (= lag); a 3-unknown batch solve costs microseconds.

The accumulated beta_f / alpha_f are relative and drift (paper section 2.3). ``anchor`` applies the
paper's reset (beta_f := 0 when both eyes are measured and beta_p ~ 0) and, more generally, pulls
the angle towards a trusted absolute estimate (beta_p from the eyes, alpha from ``pitch``) with a
small gain, or snaps to it after a persistent disagreement.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

from headchair_vision.core.flow_field import (
    pivot_from_face, plane_depths, solve_pivot, to_head_angles)
from headchair_vision.core.flow_track import FlowTrackConfig, PointFlow, track_points

__all__ = ['FlowPoseConfig', 'FlowPose', 'FlowPoseEstimator', 'AxisAnchor']


@dataclass(frozen=True)
class FlowPoseConfig:
    """Settings of the flow pose (angles in rad, lengths in mm, pixels in px).

    pivot_back_mm: distance from the eyes back to the head's rotation centre (neck).
    slide_ridge: None = pure pivot model; else ridge weight of an extra free slide (flow_field).
    min_points: fewest forward-backward survivors for a usable frame.
    max_step_rad: largest believable per-frame change (paper: < 5 deg between frames).
    max_pitch_rate_rad_s: the pitch step may be larger on slower cameras, up to
        max(max_step_rad, max_pitch_rate_rad_s * dt) and never above 3 max_step_rad (a pause
        in a replay is not a licence for any step). At 10 fps a 15 deg nod in 0.3 s moves
        5.3 deg a frame, which the 5 deg limit dropped as lost flow, and the flow then restarted
        from an eye pair stuck on the eyebrows, with nothing left to contradict it. The yaw keeps
        the paper's limit: the flow integrates yaw steps that large poorly (measured: a fused β of
        -26 deg at -20 deg when 13 deg steps of a 10 fps turn were let in).
    max_lost_frames: frames without usable flow after which the angles are invalid.
    step_variance_floor: variance added per frame on top of the solver's (rad^2).
    """

    pivot_back_mm: float = 100.0
    slide_ridge: Optional[float] = None
    min_points: int = 6
    max_step_rad: float = math.radians(5.0)
    max_pitch_rate_rad_s: float = math.radians(150.0)
    max_lost_frames: int = 3
    step_variance_floor: float = math.radians(0.02) ** 2
    track: FlowTrackConfig = FlowTrackConfig()

    def __post_init__(self) -> None:
        if self.pivot_back_mm < 0:
            raise ValueError(f'pivot_back_mm must be >= 0, got {self.pivot_back_mm}')
        if self.min_points < 3:
            raise ValueError(f'min_points must be >= 3, got {self.min_points}')


class FlowPose(NamedTuple):
    """Accumulated flow angles (rad) and their variances (rad^2) after one frame.

    valid: (3,) bool per angle: started or anchored, no long loss, and tracked on this frame
        (a frame bridged over a short loss keeps the state but publishes nothing as valid).
    tracked: this frame's flow was usable. num_points: forward-backward survivors this frame.
    step: this frame's head rotation (alpha, beta, gamma) in rad (zeros when not tracked).
    """

    alpha: float
    beta: float
    gamma: float
    variance: np.ndarray
    valid: np.ndarray
    tracked: bool
    num_points: int
    step: np.ndarray


class FlowPoseEstimator:
    """Accumulates the motion-field rotations of a face between consecutive frames."""

    def __init__(self, config: FlowPoseConfig = FlowPoseConfig()) -> None:
        self.config = config
        self.angles = np.zeros(3)
        self.variance = np.zeros(3)
        self.valid = np.zeros(3, dtype=bool)
        self._prev_gray: Optional[np.ndarray] = None
        self._prev_points: Optional[np.ndarray] = None
        self._lost = 0
        self._last_step = np.zeros(3)

    def reset(self) -> None:
        """Forget everything (new user, new sequence)."""
        self.__init__(self.config)  # type: ignore[misc]

    def start(self, angles: Optional[np.ndarray] = None,
              variance: Optional[np.ndarray] = None) -> None:
        """Declare the current angles known (e.g. from the calibrated neutral pose or beta_p)."""
        self.angles = np.zeros(3) if angles is None else np.asarray(angles, float).copy()
        self.variance = np.zeros(3) if variance is None else np.asarray(variance, float).copy()
        self.valid = np.ones(3, dtype=bool)
        self._lost = 0

    def update(self, gray: np.ndarray, points: Optional[np.ndarray], focal_px: float,
               principal_px: tuple[float, float], face_px: Optional[np.ndarray],
               depth_mm: float, dt_s: Optional[float] = None) -> FlowPose:
        """Process one frame.

        Args:
            gray: this frame, uint8 grey.
            points: this frame's face corner points (N, 2) px, tracked into the next frame; None or
                too few -> the survivors tracked into this frame are reused (lighting drop).
            focal_px: pinhole focal length (px).
            principal_px: pinhole principal point (px).
            face_px: image point of the eyes' midpoint (px), where the pivot is behind; None -> the
                centroid of the tracked points.
            depth_mm: distance of that face point from the camera (mm).
            dt_s: time since the previous frame (s); None: max_step_rad alone.
        """
        cfg = self.config
        limit = np.full(3, cfg.max_step_rad)
        if dt_s is not None and math.isfinite(dt_s) and dt_s > 0:
            limit[0] = min(max(cfg.max_step_rad, cfg.max_pitch_rate_rad_s * dt_s),
                           3.0 * cfg.max_step_rad)
        step = np.zeros(3)
        n_ok = 0
        tracked = False
        if self._prev_gray is not None and self._prev_points is not None:
            flow = track_points(self._prev_gray, gray, self._prev_points, cfg.track)
            n_ok = flow.p0.shape[0]
            if n_ok >= cfg.min_points:
                sol_step, var = self._solve(flow, focal_px, principal_px, face_px, depth_mm)
                if np.all(np.isfinite(sol_step)) and np.all(np.abs(sol_step) <= limit):
                    step = sol_step
                    tracked = True
                    self._last_step = step
                    self.angles = self.angles + step
                    self.variance = self.variance + var + cfg.step_variance_floor
                    self._lost = 0
            survivors = flow.p1
        else:
            survivors = np.zeros((0, 2), np.float32)
        fresh = points is not None and len(points) >= cfg.min_points
        use = points if fresh else survivors
        if tracked or self._prev_gray is None:
            self._set_reference(gray, use)
        else:
            self._last_step = np.zeros(3)
            self._lost += 1
            if self._lost > cfg.max_lost_frames:
                # The motion since the last good frame is unknown: the relative angles are too.
                self.valid[:] = False
                self._set_reference(gray, use)
            # else keep the last good frame as reference, so that the next flow spans the gap.
        return self.pose(tracked, n_ok, step)

    def pose(self, tracked: bool = False, num_points: int = 0,
             step: Optional[np.ndarray] = None) -> FlowPose:
        """The current angles as a FlowPose; valid only on a tracked frame (never a held value)."""
        return FlowPose(float(self.angles[0]), float(self.angles[1]), float(self.angles[2]),
                        self.variance.copy(), self.valid & tracked, tracked, num_points,
                        np.zeros(3) if step is None else step)

    def anchor(self, axis: int, anchor: 'AxisAnchor', absolute: float, absolute_var: float,
               trusted: bool) -> None:
        """Apply drift control to one axis (0 alpha, 1 beta) against an absolute estimate."""
        a, v, ok = anchor.apply(float(self.angles[axis]), float(self.variance[axis]), absolute,
                                absolute_var, trusted, bool(self.valid[axis]),
                                float(self._last_step[axis]))
        self.angles[axis], self.variance[axis], self.valid[axis] = a, v, ok

    def _set_reference(self, gray: np.ndarray, points: np.ndarray) -> None:
        self._prev_gray = gray
        self._prev_points = np.asarray(points, np.float32).reshape(-1, 2)

    def _solve(self, flow: PointFlow, focal_px: float, principal_px: tuple[float, float],
               face_px: Optional[np.ndarray], depth_mm: float) -> tuple[np.ndarray, np.ndarray]:
        pp = np.asarray(principal_px, dtype=np.float64)
        xy = flow.p0.astype(np.float64) - pp
        uv = flow.p1.astype(np.float64) - flow.p0.astype(np.float64)
        centre = (np.asarray(face_px, float) - pp) if face_px is not None else xy.mean(axis=0)
        alpha, beta = float(self.angles[0]), float(self.angles[1])
        pivot = pivot_from_face(centre, depth_mm, focal_px, self.config.pivot_back_mm, alpha, beta)
        face_mm = np.array([centre[0] * depth_mm / focal_px, centre[1] * depth_mm / focal_px,
                            depth_mm])
        depths = plane_depths(xy[:, 0], xy[:, 1], focal_px, face_mm, alpha, beta)
        sol = solve_pivot(xy[:, 0], xy[:, 1], uv[:, 0], uv[:, 1], focal_px, pivot, depths,
                          self.config.slide_ridge)
        return to_head_angles(sol.omega_f), np.abs(np.diag(sol.covariance))


@dataclass
class AxisAnchor:
    """Drift control of one flow angle against an absolute estimate (rad).

    zero_band_rad: |absolute| below this with a trusted absolute -> the paper's reset to 0.
    gain: fraction of the disagreement removed per trusted frame (0 = paper reset only).
    gate_rad: disagreements above this are not blended (one of the two is wrong) ...
    snap_frames: ... unless they persist this many trusted frames: then snap to the absolute.
    still_rad: blend and reset only while this frame's flow step is smaller (head still): the
        absolute estimate comes from Kalman-filtered eyes and lags a moving head (~1 deg at
        70 deg/s), while the flow does not; pulling during motion would import that lag.
    """

    zero_band_rad: float = math.radians(0.5)
    gain: float = 0.05
    gate_rad: float = math.radians(6.0)
    snap_frames: int = 15
    still_rad: float = math.radians(0.4)
    _disagree: int = 0

    def apply(self, flow_angle: float, flow_var: float, absolute: float, absolute_var: float,
              trusted: bool, flow_valid: bool, step: float = 0.0) -> tuple[float, float, bool]:
        """Return the anchored (angle, variance, valid) of the flow estimate for this frame.

        ``step`` is this frame's flow change of the angle (rad).
        """
        if not trusted or not math.isfinite(absolute):
            return flow_angle, flow_var, flow_valid
        if not flow_valid:
            self._disagree = 0
            return absolute, absolute_var, True
        if abs(step) >= self.still_rad:
            return flow_angle, flow_var, True
        diff = absolute - flow_angle
        # paper section 2.3: beta_f := 0 when beta_p = 0, unless they disagree by more than the
        # gate: an eye pair stuck where the eyes were (an eyebrow moving into it as the head
        # nods) reads 0 while the flow saw the nod, and the reset erased the only contradiction.
        if abs(absolute) < self.zero_band_rad and abs(diff) <= self.gate_rad:
            self._disagree = 0
            return 0.0, absolute_var, True
        if abs(diff) > self.gate_rad:
            self._disagree += 1
            if self._disagree >= self.snap_frames:
                self._disagree = 0
                return absolute, absolute_var, True
            return flow_angle, flow_var, True
        self._disagree = 0
        g = self.gain
        return flow_angle + g * diff, (1 - g) * flow_var + g * absolute_var, True
