"""Whole-pipeline runs on rendered ground truth: β_p, β_f, fused β and α per frame.

Shared by the accuracy tests, bench/bench_flow_fusion.py and the figure script, so that every
number in docs/flow-fusion.md comes from the code the nodes run: FrameProcessor (β_p, eye pitch),
FlowProcessor (α_f, β_f) and headchair_fusion's HeadFusion (fused β, α), in-process.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, List, Optional, Sequence, Tuple

import cv2
import numpy as np

from headchair_fusion.core import FLOW, HOMOGRAPHY, HeadFusion, HeadFusionConfig, HeadSample

from .flow_processor import FlowProcessorConfig
from .flow_stage import FlowFusionStage
from .pipeline import FrameProcessor, ProcessorConfig
from .render import RenderConfig, true_eye_pixels
from .sequences import FramePose, render_sequence

__all__ = ['RenderedRun', 'run_rendered', 'fuse_run', 'hide_eyes', 'dim_light']

FrameHook = Callable[[FramePose, np.ndarray], np.ndarray]


def hide_eyes(cfg: RenderConfig, t0: float, t1: float) -> FrameHook:
    """A frame hook that puts a hand-coloured box over both eyes for t0 <= t < t1 (s)."""
    def hook(fp: FramePose, img: np.ndarray) -> np.ndarray:
        if not t0 <= fp.t < t1:
            return img
        e = true_eye_pixels(cfg, fp.pose)
        (x0, y0), (x1, y1) = (e.min(0) - [16, 10]).astype(int), (e.max(0) + [16, 10]).astype(int)
        out = img.copy()
        cv2.rectangle(out, (int(x0), int(y0)), (int(x1), int(y1)), (40, 60, 90), -1)
        return out
    return hook


def dim_light(t0: float, t1: float, gain: float = 0.05) -> FrameHook:
    """A frame hook that scales the image by ``gain`` for t0 <= t < t1 (s): a lighting drop."""
    def hook(fp: FramePose, img: np.ndarray) -> np.ndarray:
        return (img * gain).astype(np.uint8) if t0 <= fp.t < t1 else img
    return hook


@dataclasses.dataclass
class RenderedRun:
    """Per-frame records of one rendered run (angles rad; times s)."""

    t: np.ndarray
    truth_beta: np.ndarray
    truth_alpha: np.ndarray
    face_visible: np.ndarray
    eyes_found: np.ndarray
    face_found: np.ndarray
    homography: List[HeadSample]
    flow: List[HeadSample]
    fused_beta: np.ndarray
    fused_alpha: np.ndarray
    seconds_part1: np.ndarray
    seconds_part2: np.ndarray   # flow + pose + fusion

    def column(self, source: str, angle: str) -> np.ndarray:
        """One source's angle per frame (NaN where invalid): source 'homography' or 'flow'."""
        samples = self.homography if source == HOMOGRAPHY else self.flow
        return np.array([getattr(s, angle) if getattr(s, f'{angle}_valid') else math.nan
                         for s in samples])


def run_rendered(cfg: RenderConfig, poses: Sequence[FramePose],
                 hook: Optional[FrameHook] = None,
                 processor: Optional[ProcessorConfig] = None,
                 flow: Optional[FlowProcessorConfig] = None,
                 fusion: Optional[HeadFusionConfig] = None) -> RenderedRun:
    """Render ``poses``, optionally alter each frame (``hook``: occlusion...), run everything."""
    frames = FrameProcessor(processor)
    stage = FlowFusionStage(flow, fusion)
    k = cfg.camera_matrix
    rec: dict[str, list] = {n: [] for n in ('t', 'tb', 'ta', 'vis', 'eyes', 'face', 'h', 'f',
                                            'b', 'a', 's1', 's2')}
    for fp, img in render_sequence(cfg, poses):
        if hook is not None:
            img = hook(fp, img)
        t0 = time.perf_counter()
        res = frames.process(img, fp.t, k)
        t1 = time.perf_counter()
        h, f, fused = stage.step(frames.last_gray, res, k)
        t2 = time.perf_counter()
        for key, val in (('t', fp.t), ('tb', math.radians(fp.pose.yaw_deg)),
                         ('ta', math.radians(fp.pose.pitch_deg)), ('vis', fp.pose.face_visible),
                         ('eyes', res.eyes_found), ('face', res.face_found), ('h', h), ('f', f),
                         ('b', fused.beta.value if fused else math.nan),
                         ('a', fused.alpha.value if fused else math.nan),
                         ('s1', t1 - t0), ('s2', t2 - t1)):
            rec[key].append(val)
    arr = {k2: np.asarray(v) for k2, v in rec.items() if k2 not in ('h', 'f')}
    return RenderedRun(arr['t'], arr['tb'], arr['ta'], arr['vis'], arr['eyes'], arr['face'],
                       rec['h'], rec['f'], arr['b'], arr['a'], arr['s1'], arr['s2'])


def fuse_run(run: RenderedRun, config: HeadFusionConfig,
             alter: Optional[Callable[[int, HeadSample], HeadSample]] = None
             ) -> Tuple[np.ndarray, np.ndarray]:
    """Re-fuse a run's recorded samples with other settings; ``alter`` may corrupt β_p samples."""
    fus = HeadFusion(config)
    beta, alpha = [], []
    for i, (h, f) in enumerate(zip(run.homography, run.flow)):
        out = fus.add(HOMOGRAPHY, alter(i, h) if alter else h) + fus.add(FLOW, f)
        beta.append(out[-1].beta.value if out else math.nan)
        alpha.append(out[-1].alpha.value if out else math.nan)
    return np.asarray(beta), np.asarray(alpha)
