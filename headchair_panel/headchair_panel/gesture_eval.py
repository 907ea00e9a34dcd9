"""The arm gesture measured on rendered sequences through the real vision pipeline.

Each frame is rendered, run through headchair_vision's FrameProcessor (the features and the
homography angles vision_node publishes come from it), and fed to EyeClosureGesture exactly as
gesture_node feeds it. A deliberate gesture is a scripted closure at least ``min_closed_s`` long
with the head held still; it is detected when one completion falls inside it. Any completion
outside a deliberate gesture is a false one (a false arm, or a false disarm on an armed chair).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, List, Optional, Sequence, Tuple

import cv2

from headchair_panel.core.gesture import EyeClosureGesture, GestureParams
from headchair_vision.core.pipeline import FrameProcessor, FrameResult
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.sequences import FramePose, render_sequence, sequence
from headchair_vision.core.tracking import EyeStatus

__all__ = ['Completion', 'Outcome', 'closures', 'detect', 'measure', 'process']


@dataclass(frozen=True)
class Completion:
    """A completed gesture: frame time (s) and whether the head was neutral before it."""

    t: float
    neutral: bool


@dataclass
class Outcome:
    """Result of one sequence."""

    name: str
    seconds: float
    gestures: List[Tuple[float, float, float, float]] = field(default_factory=list)
    detected: List[Optional[Completion]] = field(default_factory=list)
    false: List[Completion] = field(default_factory=list)


def process(name: str, **render) -> List[Tuple[FramePose, FrameResult]]:
    """Render a named sequence and run a fresh (auto-calibrating) FrameProcessor over it."""
    cv2.setNumThreads(1)
    cfg = RenderConfig(**render)
    proc = FrameProcessor()
    return [(fp, proc.process(img, fp.t, cfg.camera_matrix))
            for fp, img in render_sequence(cfg, sequence(name))]


def detect(results: Iterable[Tuple[FramePose, FrameResult]],
           params: Optional[GestureParams] = None) -> List[Completion]:
    """Every completion of the detector over the frames, fed as gesture_node feeds it."""
    det = EyeClosureGesture(params)
    out: List[Completion] = []
    for fp, res in results:
        det.on_head(fp.t, res.alpha_p, res.beta_p, res.valid and math.isfinite(res.alpha_p))
        e = res.ellipse if res.face_found else None
        measured = EyeStatus.MEASURED in (res.right_status, res.left_status)
        cx, cy, size = (e.cx, e.cy, max(e.l1, e.l2)) if e else (math.nan,) * 3
        neutral = det.on_features(fp.t, res.face_found, measured, cx, cy, size)
        if neutral is not None:
            out.append(Completion(fp.t, neutral))
    return out


Span = Tuple[float, float, float, float]


def closures(poses: Sequence[FramePose], min_closed_s: float) -> List[Span]:
    """(start, end, yaw, pitch) of every deliberate gesture: eyes shut, head held still."""
    out, start, still = [], None, True
    for i, fp in enumerate(poses):
        if fp.pose.eyes_closed and start is None:
            start, still = fp, True
        if start is not None:
            still = still and (fp.pose.yaw_deg, fp.pose.pitch_deg) == (start.pose.yaw_deg,
                                                                       start.pose.pitch_deg)
        last = i + 1 == len(poses) or not poses[i + 1].pose.eyes_closed
        if fp.pose.eyes_closed and last:
            if still and fp.t - start.t + 1.0 / 30.0 >= min_closed_s - 1e-6:
                out.append((start.t, fp.t, start.pose.yaw_deg, start.pose.pitch_deg))
            start = None
    return out


def measure(name: str, params: Optional[GestureParams] = None, min_closed_s: float = 1.8,
            **render) -> Outcome:
    """Detections and false completions of the gesture over one rendered sequence."""
    results = process(name, **render)
    found = detect(results, params)
    poses = [fp for fp, _ in results]
    out = Outcome(name, poses[-1].t + 1.0 / 30.0, closures(poses, min_closed_s))
    used = set()
    for a, b, _, _ in out.gestures:
        hit = next((c for c in found if a <= c.t <= b + 0.1 and c not in used), None)
        if hit is not None:
            used.add(hit)
        out.detected.append(hit)
    out.false = [c for c in found if c not in used]
    return out
