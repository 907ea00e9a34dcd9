"""headchair_estimate's optical-flow + fusion stage: α, β_f and fused β per frame, in-process.

The same objects as the nodes (FlowProcessor as in vision_node, headchair_fusion's HeadFusion as
in fusion_node), fed with the same samples, so the CSV and the ROS graph agree. Plugs into
``headchair_estimate`` as a ``ColumnEstimator``.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Dict, Optional, Tuple

import numpy as np

from headchair_fusion.core import (FLOW, HOMOGRAPHY, FusedHead, HeadFusion, HeadFusionConfig,
                                   HeadSample)

from .flow_processor import FlowProcessor, FlowProcessorConfig, FlowResult
from .pipeline import FrameResult
from .skin import equalized_luminance

__all__ = ['FlowFusionStage', 'homography_sample', 'flow_sample']

NAN = float('nan')


def homography_sample(res: FrameResult) -> HeadSample:
    """β_p and the eye fit's absolute pitch of one frame as a fusion sample (rad, rad^2)."""
    ok = bool(res.valid)
    a_ok = ok and math.isfinite(res.alpha_p)
    var = res.beta_variance if math.isfinite(res.beta_variance) else math.inf
    return HeadSample(res.stamp, res.alpha_p if a_ok else math.nan, res.beta_p if ok else math.nan,
                      math.nan, var, var, math.inf, a_ok, ok, False)


def flow_sample(flow: FlowResult) -> HeadSample:
    """α_f, β_f, γ_f of one frame as a fusion sample; invalid angles are NaN."""
    v = [bool(x) for x in flow.valid]
    ang = [a if ok else math.nan for a, ok in zip((flow.alpha, flow.beta, flow.gamma), v)]
    var = [float(x) if ok else math.inf for x, ok in zip(flow.variance, v)]
    return HeadSample(flow.stamp, ang[0], ang[1], ang[2], var[0], var[1], var[2], v[0], v[1], v[2])


class FlowFusionStage:
    """Fills ``alpha_deg``, ``beta_f_deg`` and ``beta_deg`` from a frame and its FrameResult."""

    def __init__(self, flow: Optional[FlowProcessorConfig] = None,
                 fusion: Optional[HeadFusionConfig] = None) -> None:
        self._flow = FlowProcessor(flow)
        self._fusion = HeadFusion(fusion or HeadFusionConfig())
        self._last_stamp = -math.inf
        self.nominal_period_s = 1.0 / 30.0
        # FrameProcessor.check_flow of the same stream: β_p against β_f and α_p against α_f
        # before fusing (mutates the FrameResult on disagreement); None fuses unchecked.
        self.cross_check: Optional[Callable[..., Tuple[str, ...]]] = None

    def step(self, gray: np.ndarray, vision: FrameResult, k: np.ndarray
             ) -> Tuple[HeadSample, HeadSample, Optional[FusedHead]]:
        """Flow pose and fusion of one frame: (homography sample, flow sample, fused head)."""
        # Offline inputs may repeat or reorder stamps (containers without timestamps, bags with
        # duplicated headers): fuse in input order, a repeated stamp taken as one nominal frame
        # period later, so that the fusion's time constants (max_gap_s...) keep their meaning.
        stamp = vision.stamp if vision.stamp > self._last_stamp else (
            self._last_stamp + self.nominal_period_s)
        self._last_stamp = stamp
        res = vision if vision.stamp == stamp else dataclasses.replace(vision, stamp=stamp)
        fl = self._flow.process(gray, res, k)
        if self.cross_check is not None:
            fl = self._flow.cross_checked(fl, vision, self.cross_check)
            # a disagreement invalidated ``vision`` in place: the stamped copy must follow it
            res = vision if vision.stamp == stamp else dataclasses.replace(vision, stamp=stamp)
        h, f = homography_sample(res), flow_sample(fl)
        out = self._fusion.add(HOMOGRAPHY, h) + self._fusion.add(FLOW, f)
        return h, f, (out[-1] if out else None)

    def columns(self, frame: np.ndarray, stamp: float, k: np.ndarray,
                vision: FrameResult) -> Dict[str, float]:
        """CSV values (degrees, NaN = not available) of one frame."""
        # The same equalized grey image FrameProcessor found the corners on.
        _, f, fused = self.step(equalized_luminance(frame), vision, k)
        beta_f = math.degrees(f.beta) if f.beta_valid else NAN
        if fused is None:
            return {'alpha_deg': NAN, 'beta_f_deg': beta_f, 'beta_deg': NAN}
        return {'alpha_deg': math.degrees(fused.alpha.value) if fused.alpha.valid else NAN,
                'beta_f_deg': beta_f,
                'beta_deg': math.degrees(fused.beta.value) if fused.beta.valid else NAN}
