"""Per-source variance recursions of the decentralized Kalman fusion (paper section 2.3).

The paper sets each source's measurement variance by sigma^2(k) = sigma^2(k-1) + lambda (beta(k)^2 -
sigma^2(k-1)), lambda = 0.01 (``SecondMomentVariance``). That tracks the running second moment of
the angle itself, not the estimator's error: both sources see the same head, so both variances
grow and shrink together with |beta|, and a source that fails while staying near the true range
(frozen, or jittering around it) is not down-weighted. ``InnovationVariance`` instead tracks the
variance of the source's innovation against the fused prediction (minus the prediction's own
variance), the usual adaptive-Kalman estimate of R: a failing source's innovations grow, so its
weight falls within a few frames, and recovers at the same rate once it agrees again.
"""
from __future__ import annotations

import enum
import math
from typing import Protocol

from headchair_fusion.core.errors import ConfigError

__all__ = ['VarianceMode', 'VarianceRecursion', 'SecondMomentVariance', 'InnovationVariance',
           'make_variance']


class VarianceMode(enum.Enum):
    """Which recursion sets a source's measurement variance."""

    PAPER = 'paper'
    INNOVATION = 'innovation'


class VarianceRecursion(Protocol):
    """A running estimate of one source's measurement variance (rad^2)."""

    variance: float

    def update(self, value: float, innovation: float, predicted_variance: float) -> float:
        """Fold in one measurement (rad), its innovation (rad) and the prior's variance (rad^2)."""
        ...


def _check(lam: float, initial: float, floor: float) -> None:
    if not 0.0 < lam <= 1.0:
        raise ConfigError(f'variance lambda must be in (0, 1], got {lam}')
    if not (floor > 0.0 and initial > 0.0 and math.isfinite(initial)):
        raise ConfigError(f'variance floor and initial value must be > 0, got {floor}, {initial}')


class SecondMomentVariance:
    """Paper recursion: sigma^2(k) = sigma^2(k-1) + lambda (beta(k)^2 - sigma^2(k-1)) (sec. 2.3)."""

    def __init__(self, lam: float = 0.01, initial: float = 1e-4, floor: float = 1e-6) -> None:
        _check(lam, initial, floor)
        self.lam, self.floor = lam, floor
        self.variance = initial

    def update(self, value: float, innovation: float, predicted_variance: float) -> float:
        # sigma^2(k) = sigma^2(k-1) + lambda (beta(k)^2 - sigma^2(k-1))  (paper section 2.3)
        self.variance = max(self.variance + self.lam * (value * value - self.variance), self.floor)
        return self.variance


class InnovationVariance:
    """Innovation recursion: sigma^2(k) = sigma^2(k-1) + lambda (r(k)^2 - P^-(k) - sigma^2(k-1))."""

    def __init__(self, lam: float = 0.05, initial: float = 1e-4, floor: float = 1e-6) -> None:
        _check(lam, initial, floor)
        self.lam, self.floor = lam, floor
        self.variance = initial

    def update(self, value: float, innovation: float, predicted_variance: float) -> float:
        # E[r^2] = R + P^-, so r^2 - P^- is one sample of R (Mehra / Sage-Husa adaptive Kalman)
        sample = innovation * innovation - predicted_variance
        self.variance = max(self.variance + self.lam * (sample - self.variance), self.floor)
        return self.variance


def make_variance(mode: VarianceMode, lam: float, initial: float, floor: float
                  ) -> VarianceRecursion:
    """Build the recursion selected by ``mode``."""
    cls = SecondMomentVariance if mode is VarianceMode.PAPER else InnovationVariance
    return cls(lam, initial, floor)
