"""headchair_estimate's optical-flow + fusion stage: α, β_f and fused β per frame, in-process.

The same objects as the nodes (FlowProcessor as in vision_node, headchair_fusion's HeadFusion as
in fusion_node), fed with the same samples, so the CSV and the ROS graph agree. Plugs into
``headchair_estimate`` as a ``ColumnEstimator``.
"""
from __future__ import annotations

import math
from typing import Dict, Optional

import numpy as np

from headchair_fusion.core import FLOW, HOMOGRAPHY, HeadFusion, HeadFusionConfig

from .flow_eval import flow_sample, homography_sample
from .flow_processor import FlowProcessor, FlowProcessorConfig
from .pipeline import FrameResult
from .skin import equalized_luminance

__all__ = ['FlowFusionStage']

NAN = float('nan')


class FlowFusionStage:
    """Fills ``alpha_deg``, ``beta_f_deg`` and ``beta_deg`` from a frame and its FrameResult."""

    def __init__(self, flow: Optional[FlowProcessorConfig] = None,
                 fusion: Optional[HeadFusionConfig] = None) -> None:
        self._flow = FlowProcessor(flow)
        self._fusion = HeadFusion(fusion or HeadFusionConfig())
        self._last_stamp = -math.inf

    def columns(self, frame: np.ndarray, stamp: float, k: np.ndarray,
                vision: FrameResult) -> Dict[str, float]:
        """CSV values (degrees, NaN = not available) of one frame."""
        # The same equalized grey image FrameProcessor found the corners on.
        gray = equalized_luminance(frame)
        # Offline inputs may repeat or reorder stamps (containers without timestamps, bags with
        # duplicated headers): fuse in input order with strictly increasing stamps.
        stamp = stamp if stamp > self._last_stamp else self._last_stamp + 1e-3
        self._last_stamp = stamp
        res = vision if vision.stamp == stamp else _with_stamp(vision, stamp)
        fl = self._flow.process(gray, res, k)
        out = self._fusion.add(HOMOGRAPHY, homography_sample(res))
        out += self._fusion.add(FLOW, flow_sample(fl))
        fused = out[-1] if out else None
        beta_f = math.degrees(fl.beta) if fl.valid[1] else NAN
        if fused is None:
            return {'alpha_deg': NAN, 'beta_f_deg': beta_f, 'beta_deg': NAN}
        return {'alpha_deg': math.degrees(fused.alpha.value) if fused.alpha.valid else NAN,
                'beta_f_deg': beta_f,
                'beta_deg': math.degrees(fused.beta.value) if fused.beta.valid else NAN}


def _with_stamp(res: FrameResult, stamp: float) -> FrameResult:
    import dataclasses
    return dataclasses.replace(res, stamp=stamp)
