"""Fusion of the homography and optical-flow head angles into the head pose of fusion_node.

beta: decentralized Kalman fusion of beta_p (absolute) and beta_f (relative, drifting) as the paper
does. alpha: the same filter on the absolute pitch carried by the homography estimate (eye
midpoint against the neutral pose, beyond the paper) and alpha_f, so that alpha does not wander;
with no absolute pitch it follows alpha_f. gamma (roll) is passed through from the flow.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple, Optional

from headchair_fusion.core.dkf import AngleFusion, AngleFusionConfig, FusedAngle, SourceConfig
from headchair_fusion.core.pairing import StampPairer
from headchair_fusion.core.variance import VarianceMode

__all__ = ['HOMOGRAPHY', 'FLOW', 'HeadSample', 'FusedHead', 'HeadFusionConfig', 'HeadFusion']

HOMOGRAPHY = 'homography'
MAX_ANGLE = math.pi / 2.0  # rad: no head turns or tilts further
FLOW = 'flow'


class HeadSample(NamedTuple):
    """One source's angles on one frame (rad, rad^2); an invalid angle is absent, not zero."""

    stamp_s: float
    alpha: float
    beta: float
    gamma: float
    alpha_variance: float
    beta_variance: float
    gamma_variance: float
    alpha_valid: bool
    beta_valid: bool
    gamma_valid: bool


class FusedHead(NamedTuple):
    """Fused head angles at one camera stamp; ``beta``/``alpha`` are FusedAngle records."""

    stamp_s: float
    alpha: FusedAngle
    beta: FusedAngle
    gamma: float
    gamma_variance: float
    gamma_valid: bool


@dataclass(frozen=True)
class HeadFusionConfig:
    """Fusion settings: the beta and alpha filters, the stamp pairing and input freshness (s).

    max_age_s: a sample whose camera stamp is older than this by the caller's clock (or more
        than ``max_future_s`` ahead of it) is refused: a backlog released by a process that was
        frozen arrives now but shows a head pose of long ago.
    """

    beta: AngleFusionConfig = AngleFusionConfig(
        sources=(SourceConfig(HOMOGRAPHY), SourceConfig(FLOW, relative=True)))
    alpha: AngleFusionConfig = AngleFusionConfig(
        sources=(SourceConfig(HOMOGRAPHY), SourceConfig(FLOW, relative=True)))
    pair_window_s: float = 0.1
    source_timeout_s: float = 0.5
    max_age_s: float = 0.15
    max_future_s: float = 0.05

    def with_mode(self, mode: VarianceMode, lam: float) -> 'HeadFusionConfig':
        """The same settings with another variance recursion for both angles."""
        return replace(self, beta=replace(self.beta, variance_mode=mode, variance_lambda=lam),
                       alpha=replace(self.alpha, variance_mode=mode, variance_lambda=lam))


def _value(valid: bool, value: float) -> Optional[float]:
    return value if valid else None


class HeadFusion:
    """Pairs samples by stamp and fuses each frame; counts rejected inputs for /diagnostics."""

    def __init__(self, config: HeadFusionConfig = HeadFusionConfig()) -> None:
        self.config = config
        self.beta = AngleFusion(config.beta)
        self.alpha = AngleFusion(config.alpha)
        self._pairer: StampPairer[HeadSample] = StampPairer(
            (HOMOGRAPHY, FLOW), config.pair_window_s, config.source_timeout_s)
        self.nan_rejected = 0
        self.stale_rejected = 0
        self.last: Optional[FusedHead] = None

    @property
    def out_of_order(self) -> int:
        """Samples rejected because their stamp was not newer than already fused ones."""
        return self._pairer.out_of_order

    def add(self, source: str, sample: HeadSample,
            now_s: Optional[float] = None) -> list[FusedHead]:
        """Add one source's sample; return the frames fused because of it, oldest first.

        ``now_s``: the caller's clock (s, the clock of the camera stamps); None skips the age
        check (offline replay of recorded poses).
        """
        if now_s is not None and math.isfinite(sample.stamp_s) and not (
                -self.config.max_future_s <= now_s - sample.stamp_s <= self.config.max_age_s):
            self.stale_rejected += 1
            return []
        if not math.isfinite(sample.stamp_s) or any(
                ok and not abs(v) <= MAX_ANGLE for ok, v in ((sample.alpha_valid, sample.alpha),
                                                             (sample.beta_valid, sample.beta))):
            # a "valid" NaN, inf or an angle no head reaches is a producer bug: drop the sample
            self.nan_rejected += 1
            return []
        return [self._fuse(t, frame) for t, frame in self._pairer.add(source, sample.stamp_s,
                                                                      sample)]

    def flush(self, now_s: Optional[float] = None) -> list[FusedHead]:
        """Fuse frames still waiting for a source that has gone quiet (timer or end of input)."""
        return [self._fuse(t, frame) for t, frame in self._pairer.flush(now_s)]

    @staticmethod
    def invalid(stamp_s: float) -> FusedHead:
        """An all-invalid head pose (no source usable), for outages seen by the caller's clock."""
        nan = FusedAngle(stamp_s, float('nan'), float('inf'), False, ())
        return FusedHead(stamp_s, nan, nan, float('nan'), float('inf'), False)

    def _fuse(self, stamp_s: float, frame: dict[str, HeadSample]) -> FusedHead:
        h, f = frame.get(HOMOGRAPHY), frame.get(FLOW)
        beta = self.beta.step(stamp_s, {
            HOMOGRAPHY: _value(h.beta_valid, h.beta) if h else None,
            FLOW: _value(f.beta_valid, f.beta) if f else None})
        alpha = self.alpha.step(stamp_s, {
            HOMOGRAPHY: _value(h.alpha_valid, h.alpha) if h else None,
            FLOW: _value(f.alpha_valid, f.alpha) if f else None})
        g_ok = bool(f is not None and f.gamma_valid and math.isfinite(f.gamma))
        out = FusedHead(stamp_s, alpha, beta, f.gamma if g_ok and f else float('nan'),
                        f.gamma_variance if g_ok and f else float('inf'), g_ok)
        self.last = out
        return out
