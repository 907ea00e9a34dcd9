"""Auto-enable for demos: wait for a still head, calibrate vision and control, then enable.

Only for inputs where no person sits in a chair (the rendered demo, a recorded bag): it
automates the button presses of the safety gate, it does not bypass them. The control node
still refuses calibration when the head moves and refuses motion until calibrated, and this
sequencer treats every refusal as "wait for stillness again and retry", up to a limit.
"""
from __future__ import annotations

import collections
import enum
import math
from typing import Deque, Optional, Tuple

__all__ = ['Step', 'StillnessDetector', 'EyeStillness', 'AutoEnableSequence']


class StillnessDetector:
    """True when α and β were valid and within ``tolerance`` (rad) for ``window_s`` seconds."""

    def __init__(self, window_s: float = 0.5, tolerance: float = math.radians(1.5)) -> None:
        if not window_s > 0 or not tolerance > 0:
            raise ValueError('window and tolerance must be > 0')
        self.window_s, self.tolerance = window_s, tolerance
        self._samples: Deque[Tuple[float, float, float]] = collections.deque()

    def reset(self) -> None:
        """Forget the history (after a calibration changed what 'neutral' means)."""
        self._samples.clear()

    def add(self, t: float, alpha: float, beta: float, valid: bool) -> None:
        """One head pose at time ``t`` (s); an invalid one restarts the window."""
        if not (valid and math.isfinite(alpha) and math.isfinite(beta)):
            self._samples.clear()
            return
        self._samples.append((t, alpha, beta))
        while self._samples and self._samples[0][0] < t - self.window_s - 0.5:
            self._samples.popleft()

    def pose(self) -> Tuple[float, float]:
        """Mean (alpha, beta) of the samples held (rad); NaN when there are none."""
        if not self._samples:
            return math.nan, math.nan
        n = len(self._samples)
        return sum(s[1] for s in self._samples) / n, sum(s[2] for s in self._samples) / n

    def still(self, window_s: Optional[float] = None) -> bool:
        """Whether the last ``window_s`` (default: the constructor's) seconds were still."""
        window = self.window_s if window_s is None else window_s
        if not self._samples:
            return False
        t_end = self._samples[-1][0]
        recent = [s for s in self._samples if s[0] >= t_end - window]
        if t_end - self._samples[0][0] < window:
            return False
        alphas = [s[1] for s in recent]
        betas = [s[2] for s in recent]
        return max(alphas) - min(alphas) <= self.tolerance and \
            max(betas) - min(betas) <= self.tolerance


class EyeStillness:
    """True when both eyes were measured and stayed put for ``window_s`` seconds.

    What vision's neutral needs before it is calibrated (no angles exist yet): each eye within
    max(``tolerance_px``, ``fraction`` x eye distance) of its mean over the window.
    """

    def __init__(self, window_s: float = 0.25, tolerance_px: float = 1.0,
                 fraction: float = 0.03) -> None:
        if not window_s > 0 or not tolerance_px > 0 or fraction < 0:
            raise ValueError('window and tolerance must be > 0')
        self.window_s, self.tolerance_px, self.fraction = window_s, tolerance_px, fraction
        self._samples: Deque[Tuple[float, float, float, float, float]] = collections.deque()

    def add(self, t: float, right: Tuple[float, float], left: Tuple[float, float],
            measured: bool) -> None:
        """Eye centroids (px) at time ``t`` (s); a frame without both eyes restarts the wait."""
        if not measured or not all(math.isfinite(v) for v in (*right, *left)):
            self._samples.clear()
            return
        self._samples.append((t, *right, *left))
        # Keep the newest sample at or before the window's start: vision drops the frames that
        # arrive while it works on a slow one (its first, with the eye cascades: 0.2-0.3 s
        # at start-up), and the eyes measured on both sides of that gap still bracket the window.
        while len(self._samples) > 1 and self._samples[1][0] <= t - self.window_s:
            self._samples.popleft()

    def still(self) -> bool:
        """Three samples or more span the window and no eye left the tolerance around its mean."""
        if len(self._samples) < 3 or self._samples[-1][0] - self._samples[0][0] < \
                self.window_s * 0.8:
            return False
        cols = list(zip(*self._samples))[1:]
        means = [sum(c) / len(c) for c in cols]
        dist = math.hypot(means[2] - means[0], means[3] - means[1])
        tol = max(self.tolerance_px, self.fraction * dist)
        return all(abs(v - m) <= tol for c, m in zip(cols, means) for v in c)


class Step(enum.Enum):
    """Where the sequence is."""

    WAIT_STILL = 'waiting for a still head'
    VISION_CALIBRATE = 'calibrating vision'
    CONTROL_CALIBRATE = 'calibrating control'
    ENABLE = 'enabling'
    DONE = 'enabled'
    FAILED = 'gave up'


class AutoEnableSequence:
    """The order of calls; the node performs them and reports each outcome back.

    WAIT_STILL -> [VISION_CALIBRATE -> WAIT_STILL ->] CONTROL_CALIBRATE -> ENABLE -> DONE.
    A refused or failed call goes back to WAIT_STILL (the step that failed is retried) until
    ``max_attempts`` refusals, then FAILED. The first still pose is the neutral one: a retry
    only starts when the head is still *near that pose* (``accept``), so a head that is still
    but pitched forward (driving) is never taken for neutral.
    """

    def __init__(self, calibrate_vision: bool, max_attempts: int = 3) -> None:
        self.step = Step.WAIT_STILL
        self._pending = [Step.VISION_CALIBRATE] if calibrate_vision else []
        self._pending += [Step.CONTROL_CALIBRATE, Step.ENABLE]
        self._attempts_left = max_attempts
        self.last_message = ''
        self.anchor: Optional[Tuple[float, float]] = None

    def accept(self, pose: Tuple[float, float], tolerance: float) -> bool:
        """Whether a still ``pose`` (alpha, beta rad) may start the next call; the first sets it."""
        if self.anchor is None:
            self.anchor = pose
            return True
        return abs(pose[0] - self.anchor[0]) <= tolerance and \
            abs(pose[1] - self.anchor[1]) <= tolerance

    @property
    def next_step(self) -> Optional[Step]:
        """The call the next still pose starts (None when none is left)."""
        return self._pending[0] if self._pending else None

    def on_still(self) -> Step:
        """The head is still: start the next call (returns the step to perform)."""
        if self.step is Step.WAIT_STILL and self._pending:
            self.step = self._pending[0]
        return self.step

    def skip_vision(self) -> None:
        """Vision offers no calibration service: go on without it."""
        if self._pending and self._pending[0] is Step.VISION_CALIBRATE:
            self._pending.pop(0)
        if self.step is Step.VISION_CALIBRATE:
            self.step = Step.WAIT_STILL

    def on_result(self, ok: bool, message: str) -> Step:
        """Outcome of the current call."""
        self.last_message = message
        if ok:
            self._pending.pop(0)
            if not self._pending:
                self.step = Step.DONE
            elif self._pending[0] is Step.ENABLE:
                self.step = Step.ENABLE         # enable right after calibration, no new wait
            else:
                self.step = Step.WAIT_STILL
            return self.step
        self._attempts_left -= 1
        self.step = Step.FAILED if self._attempts_left <= 0 else Step.WAIT_STILL
        return self.step
