"""Neutral-pose calibration: average alpha, beta over ~1 s of a still, continuously seen head."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

from headchair_control.core.errors import ControlError


@dataclass(frozen=True)
class Neutral:
    """Calibrated neutral pose (rad) and the chair heading at that moment (rad, None if unknown)."""

    alpha: float
    beta: float
    psi: Optional[float] = None


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of one calibration: ``neutral`` on success, else ``None`` and the refusal reason."""

    neutral: Optional[Neutral]
    reason: str

    @property
    def success(self) -> bool:
        return self.neutral is not None


class NeutralCalibrator:
    """Collects head samples from ``start`` on and decides once ``duration`` seconds are covered.

    Refuses (instead of averaging garbage) when no valid pose arrives for longer than ``max_gap``
    (the face lost, or samples stopped), or when alpha or beta spread more than
    ``still_tolerance`` peak-to-peak: a neutral taken from a moving head would offset every later
    command. A single invalid pose (a frame the pipeline dropped) is skipped, never averaged.
    """

    def __init__(self, duration: float = 1.0, still_tolerance: float = math.radians(4.0),
                 max_gap: float = 0.2, min_samples: int = 5) -> None:
        if duration <= 0.0 or still_tolerance <= 0.0 or max_gap <= 0.0 or min_samples < 1:
            raise ControlError('calibration duration, still_tolerance, max_gap must be > 0 and '
                               'min_samples >= 1')
        self._duration, self._tol, self._gap, self._min = duration, still_tolerance, max_gap, \
            min_samples
        self._start: Optional[float] = None
        self._last: float = 0.0
        self._samples: List[Tuple[float, float]] = []

    @property
    def active(self) -> bool:
        """True between ``start`` and the result."""
        return self._start is not None

    def start(self, t: float) -> None:
        """Begin a new collection at time ``t`` (s)."""
        self._start, self._last, self._samples = t, t, []

    def _finish(self, neutral: Optional[Neutral], reason: str) -> CalibrationResult:
        self._start = None
        return CalibrationResult(neutral, reason)

    def add(self, t: float, alpha: float, beta: float, valid: bool,
            psi: Optional[float] = None) -> Optional[CalibrationResult]:
        """Feed one head sample (rad); return the result once decided, else None."""
        if self._start is None:
            return None
        gap = self.tick(t)
        if gap is not None:
            return gap
        if not valid or not (math.isfinite(alpha) and math.isfinite(beta)):
            return None
        self._last = t
        self._samples.append((alpha, beta))
        spread_a = max(s[0] for s in self._samples) - min(s[0] for s in self._samples)
        spread_b = max(s[1] for s in self._samples) - min(s[1] for s in self._samples)
        if max(spread_a, spread_b) > self._tol:
            return self._finish(None, (
                f'refused: head moved during calibration (alpha spread '
                f'{math.degrees(spread_a):.1f} deg, beta spread {math.degrees(spread_b):.1f} deg > '
                f'{math.degrees(self._tol):.1f} deg); hold still and look straight ahead'))
        if t - self._start >= self._duration and len(self._samples) >= self._min:
            n = len(self._samples)
            neutral = Neutral(sum(s[0] for s in self._samples) / n,
                              sum(s[1] for s in self._samples) / n, psi)
            return self._finish(neutral, (
                f'calibrated from {n} samples over {t - self._start:.2f} s: neutral alpha '
                f'{math.degrees(neutral.alpha):.1f} deg, beta '
                f'{math.degrees(neutral.beta):.1f} deg'))
        return None

    def tick(self, t: float) -> Optional[CalibrationResult]:
        """Check the clock without a sample (s); refuse when head poses stopped arriving."""
        if self._start is None:
            return None
        if t - self._last > self._gap:
            return self._finish(None, (
                f'refused: no valid head pose for {t - self._last:.2f} s during calibration '
                f'(face lost or head pose invalid?)'))
        return None
