"""Optical-flow head pose of one camera stream, on top of FrameProcessor's per-frame result.

:class:`FlowProcessor` is the optical-flow half of the per-camera pipeline: it takes the grey frame
and
the :class:`~.pipeline.FrameResult` of the same frame (face ellipse, corner points, eyes, β_p,
absolute pitch) and returns α_f, β_f, γ_f with variances. vision_node and headchair_estimate both
call ``FrameProcessor.process`` and then this, so the nodes and the offline CLI run the same code.

Drift control (paper §2.3 and beyond): whenever β_p is *trusted* — calibrated, both eyes measured
this frame (not predicted) — β_f is reset to 0 if β_p ≈ 0 (the paper's rule) and otherwise pulled
towards β_p (``AxisAnchor``); α_f likewise towards the absolute pitch of the eye fit.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, NamedTuple, Optional, Tuple

import numpy as np

from .flow_pose import AxisAnchor, FlowPoseConfig, FlowPoseEstimator
from .pipeline import FrameResult, ProcessorConfig
from .tracking import EyeStatus

__all__ = ['FlowProcessorConfig', 'FlowResult', 'FlowProcessor']


@dataclasses.dataclass(frozen=True)
class FlowProcessorConfig:
    """Settings of the flow half of the pipeline (rad, mm, px).

    pose: the flow pose estimator (pivot distance, LK settings, loss handling).
    yaw_anchor / pitch_anchor: drift control of β_f against β_p and of α_f against α_p.
    eye_distance_mm: IPD used for the face depth (mm).
    default_depth_mm: face depth before any eyes were seen (mm).
    absolute_pitch: anchor α_f to the eye fit's pitch (False = relative α_f only, as the paper).
    inner_fraction: flow points are kept inside this fraction of the face ellipse's radii.
    """

    pose: FlowPoseConfig = FlowPoseConfig()
    yaw_anchor: AxisAnchor = dataclasses.field(default_factory=AxisAnchor)
    pitch_anchor: AxisAnchor = dataclasses.field(default_factory=AxisAnchor)
    eye_distance_mm: float = 63.0
    default_depth_mm: float = 600.0
    absolute_pitch: bool = True
    inner_fraction: float = 0.55

    @classmethod
    def matching(cls, part1: ProcessorConfig, **overrides: object) -> 'FlowProcessorConfig':
        """Flow settings sharing part 1's head geometry (pivot distance, IPD), for node and CLI."""
        pose = dataclasses.replace(FlowPoseConfig(), pivot_back_mm=part1.pivot_behind_mm)
        return dataclasses.replace(cls(pose=pose, eye_distance_mm=part1.eye_distance_mm),
                                   **overrides)  # type: ignore[arg-type]


class FlowResult(NamedTuple):
    """Flow angles of one frame (rad, rad^2), per-angle validity and diagnostics."""

    stamp: float
    alpha: float
    beta: float
    gamma: float
    variance: np.ndarray
    valid: np.ndarray
    tracked: bool
    num_points: int
    trusted_absolute: bool
    seconds: float


class FlowProcessor:
    """Stateful flow pose of one camera stream (one instance per camera)."""

    def __init__(self, config: Optional[FlowProcessorConfig] = None) -> None:
        self.config = config or FlowProcessorConfig()
        self._pose = FlowPoseEstimator(self.config.pose)
        # Each axis keeps its own disagreement counter: copy the configured anchors.
        self._yaw_anchor = dataclasses.replace(self.config.yaw_anchor)
        self._pitch_anchor = dataclasses.replace(self.config.pitch_anchor)
        self._depth_mm = self.config.default_depth_mm
        self._depth_fixed = False
        self._mid: Optional[np.ndarray] = None
        self._stamp: Optional[float] = None

    def reset(self) -> None:
        """Forget the flow state (new user or new sequence)."""
        self.__init__(self.config)  # type: ignore[misc]

    def set_geometry(self, eye_distance_mm: float, pivot_behind_mm: float) -> None:
        """The user's head geometry (a calibration turn): the same pivot as β_p's fit."""
        pose = dataclasses.replace(self.config.pose, pivot_back_mm=pivot_behind_mm)
        self.config = dataclasses.replace(self.config, pose=pose, eye_distance_mm=eye_distance_mm)
        self._pose.config = pose

    def process(self, gray: np.ndarray, res: FrameResult, k: np.ndarray) -> FlowResult:
        """Flow pose of frame ``gray`` whose FrameProcessor result is ``res`` (intrinsics K)."""
        t0 = time.perf_counter()
        k = np.asarray(k, float)
        f = float(0.5 * (k[0, 0] + k[1, 1]))
        pp = (float(k[0, 2]), float(k[1, 2]))
        if res.eyes_found:
            self._mid = 0.5 * (np.asarray(res.right_eye) + np.asarray(res.left_eye))
        self._update_depth(res, f)
        points = self._inner_points(res)
        dt = res.stamp - self._stamp if self._stamp is not None else None
        self._stamp = res.stamp
        pose = self._pose.update(gray, points, f, pp, self._mid if res.eyes_found else None,
                                 self._depth_mm, dt)
        trusted = bool(res.calibrated and res.right_status == EyeStatus.MEASURED
                       and res.left_status == EyeStatus.MEASURED and math.isfinite(res.beta_p))
        beta_var = res.beta_variance if math.isfinite(res.beta_variance) else 1e-4
        was_valid = self._pose.valid.copy()
        self._pose.anchor(1, self._yaw_anchor, res.beta_p, beta_var, trusted)
        if self.config.absolute_pitch:
            self._pose.anchor(0, self._pitch_anchor, res.alpha_p, beta_var,
                              trusted and math.isfinite(res.alpha_p))
        elif trusted and not self._pose.valid[0]:
            self._pose.anchor(0, self._pitch_anchor, 0.0, beta_var, True)  # start relative at 0
        if trusted and not self._pose.valid[2]:
            self._pose.angles[2], self._pose.valid[2] = 0.0, True  # roll relative to neutral
        # A frame whose flow was not measured publishes no held value: an angle is valid only
        # when tracked, or when it was (re)started from beta_p on this very frame.
        out = self._pose.pose(True, pose.num_points, pose.step)
        valid = out.valid & (pose.tracked | (~was_valid & trusted))
        out = out._replace(valid=valid)
        return FlowResult(res.stamp, out.alpha, out.beta, out.gamma, out.variance, out.valid,
                          out.tracked, out.num_points, trusted, time.perf_counter() - t0)

    def cross_checked(self, fl: FlowResult, res: FrameResult,
                      check: Callable[..., Tuple[str, ...]]) -> FlowResult:
        """``fl`` after the eyes' cross-check (FrameProcessor.check_flow) of frame ``res``.

        On any disagreement nothing from the flow is published this frame. On β neither is
        trusted and the flow restarts from β_p; on α alone it keeps its state: its pitch is the
        one witness of a nod the re-acquired eyes may not follow.
        """
        axes = check(res, fl.beta, bool(fl.valid[1]), fl.alpha, bool(fl.valid[0]))
        if not axes:
            return fl
        if 'beta' in axes:
            self.reset()
        return fl._replace(valid=np.zeros(3, bool))

    def _inner_points(self, res: FrameResult) -> Optional[np.ndarray]:
        """Corner points well inside the face ellipse (``inner_fraction`` of its radii).

        Points near the face outline have LK windows that straddle the static background, which
        pulls their flow towards zero (measured: -10 % of alpha_f when the head tilts back).
        """
        if not res.face_found or res.ellipse is None or not len(res.corners):
            return None
        e = res.ellipse
        d = np.asarray(res.corners, float) - np.array([e.cx, e.cy])
        c, s = np.cos(e.angle), np.sin(e.angle)
        u = (d[:, 0] * c + d[:, 1] * s) / max(0.5 * e.l1, 1e-6)
        v = (-d[:, 0] * s + d[:, 1] * c) / max(0.5 * e.l2, 1e-6)
        keep = u * u + v * v <= self.config.inner_fraction ** 2
        return np.asarray(res.corners)[keep]

    def _update_depth(self, res: FrameResult, f: float) -> None:
        """Face depth from the measured eye distance; frozen at the first calibrated frame.

        Only a scale of the flow-to-rotation gain: the calibrated (frontal) value is the most
        accurate, since a turned head foreshortens the eye distance.
        """
        if self._depth_fixed or not (res.eyes_found and res.right_status == EyeStatus.MEASURED
                                     and res.left_status == EyeStatus.MEASURED):
            return
        d = float(np.linalg.norm(np.asarray(res.left_eye) - np.asarray(res.right_eye)))
        if d > 4.0:
            self._depth_mm = f * self.config.eye_distance_mm / d
            self._depth_fixed = bool(res.calibrated)
