"""The user's hands-free arm/disarm gesture: the eyes closed for a while, the head still.

Why this gesture: driving is done with open eyes (the user looks where the chair goes), so a
long closure never happens while driving; blinks last 0.1-0.4 s, far below the hold. The head
must stay still (the face centre may not move more than a small fraction of the face's size),
which rules out a closure made while turning. Arming also needs the head at neutral (the last
open-eye pose before the closure), so the gate's own neutral check lets motion start at once
when the eyes open. And the chair stops by itself while the gesture is made: without open eyes
vision has no pose, and the gate brings the command to zero within its head timeout.

"Closed" is what vision reports: a face found and neither eye measured on this frame (both
predicted or lost). The detector takes the features and the head pose as they arrive and says
when a gesture completed; the node decides, from the gate's state, whether that arms or disarms.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

__all__ = ['GestureParams', 'GesturePhase', 'EyeClosureGesture']


@dataclass(frozen=True)
class GestureParams:
    """Thresholds of the gesture (s, rad, fractions of the face's major axis).

    Attributes:
        hold_s: the eyes stay closed this long (the gesture completes while they are still shut).
        show_after_s: "arming…" / "disarming…" is shown from this much closure on, so a blink
            does not flash on the panel.
        still_fraction: the face centre may move at most this fraction of the face ellipse's
            major axis from where it was when the eyes closed (the median of the closure's first
            ``REFERENCE_FRAMES``); ``far_frames`` frames in a row farther than that break it, a
            single odd skin region does not.
        neutral_tolerance: to arm, |α| and |β| of the last open-eye pose must be below this.
        pose_max_age_s: that pose must be at most this old when the eyes close.
        reopen_s: after a completed (or broken) gesture, the eyes must be open this long before
            the next gesture starts counting.
        face_gap_s: frames without a face inside a closure are tolerated this long (the
            localizer misses a frame now and then when no eye is visible); a longer gap breaks it.
    """

    hold_s: float = 1.5
    show_after_s: float = 0.5
    still_fraction: float = 0.03
    neutral_tolerance: float = math.radians(6.0)
    pose_max_age_s: float = 0.6
    reopen_s: float = 0.5
    face_gap_s: float = 0.3
    far_frames: int = 3

    def __post_init__(self) -> None:
        if not 0.5 <= self.hold_s <= 5.0:
            raise ValueError(f'hold_s must be in [0.5, 5] s, got {self.hold_s}')
        if not 0.0 <= self.show_after_s < self.hold_s:
            raise ValueError('show_after_s must be in [0, hold_s)')
        if not 0.0 < self.still_fraction <= 0.5:
            raise ValueError('still_fraction must be in (0, 0.5]')
        if not 0.0 < self.neutral_tolerance <= 0.5:
            raise ValueError('neutral_tolerance must be in (0, 0.5] rad')
        if not 1 <= self.far_frames <= 30:
            raise ValueError('far_frames must be in [1, 30]')
        if self.pose_max_age_s <= 0.0 or self.reopen_s < 0.0 or self.face_gap_s < 0.0:
            raise ValueError('pose_max_age_s must be > 0, reopen_s and face_gap_s >= 0')


class GesturePhase(enum.Enum):
    """Where the detector is."""

    OPEN = 'open'            # eyes open (or no face): nothing is being made
    CLOSING = 'closing'      # eyes closed, head still, not long enough yet
    DONE = 'done'            # completed or broken: waiting for the eyes to be open again


REFERENCE_FRAMES = 5


@dataclass
class Closure:
    """What the detector knows about the current closure."""

    started: float                  # s
    neutral: bool                   # the last open-eye pose was fresh and near neutral
    first: List[Tuple[float, float, float]] = field(default_factory=list)  # cx, cy, size (px)
    far: int = 0                    # consecutive frames away from the reference

    def moved(self, cx: float, cy: float, size: float, fraction: float) -> Optional[float]:
        """Distance (px) from the reference centre if beyond ``fraction`` of the face size."""
        if len(self.first) < REFERENCE_FRAMES:
            self.first.append((cx, cy, size))
        ref = np.median(np.asarray(self.first), axis=0)
        d = math.hypot(cx - ref[0], cy - ref[1])
        return d if d > fraction * ref[2] else None


class EyeClosureGesture:
    """Feed it every frame's features and every head pose; ``on_features`` reports completions."""

    def __init__(self, params: Optional[GestureParams] = None) -> None:
        self.p = params or GestureParams()
        self.phase = GesturePhase.OPEN
        self.closure: Optional[Closure] = None
        self.broken = ''                    # why the last closure did not count ('' if it did)
        self._pose: Optional[Tuple[float, float, float]] = None    # t, alpha, beta (open eyes)
        self._open_since: Optional[float] = None
        self._face_seen = -math.inf
        self._last_t = -math.inf

    def on_head(self, t: float, alpha: float, beta: float, valid: bool) -> None:
        """A head pose (rad, relative to neutral); only valid ones define 'neutral before'."""
        if valid and math.isfinite(alpha) and math.isfinite(beta):
            self._pose = (t, alpha, beta)

    def on_features(self, t: float, face_found: bool, eye_measured: bool, cx: float, cy: float,
                    size: float) -> Optional[bool]:
        """One frame: None, or the completed gesture's 'head was neutral' flag (arm needs True).

        ``eye_measured``: at least one eye measured on this frame; ``cx, cy, size``: the face
        ellipse centre and major axis (px).
        """
        if t < self._last_t:                # time went back (a replay restarted): start over
            self.reset()
        self._last_t = t
        face_ok = face_found and all(math.isfinite(v) for v in (cx, cy, size)) and size > 0
        if face_ok:
            self._face_seen = t
        elif self.phase is GesturePhase.CLOSING and t - self._face_seen <= self.p.face_gap_s:
            return None                     # a missed frame inside a closure: neither open nor shut
        if not face_ok or eye_measured:
            return self._open(t, face_ok)
        self._open_since = None
        if self.phase is GesturePhase.DONE:
            return None
        if self.phase is GesturePhase.OPEN:
            pose = self._pose
            tol = self.p.neutral_tolerance
            neutral = pose is not None and t - pose[0] <= self.p.pose_max_age_s and \
                abs(pose[1]) <= tol and abs(pose[2]) <= tol
            self.closure = Closure(t, neutral)
            self.phase = GesturePhase.CLOSING
            self.broken = ''
        c = self.closure
        moved = c.moved(cx, cy, size, self.p.still_fraction)
        c.far = 0 if moved is None else c.far + 1
        if c.far >= self.p.far_frames:
            self._break(f'the head moved {moved:.1f} px with the eyes closed')
            return None
        if t - c.started >= self.p.hold_s:
            self.phase = GesturePhase.DONE
            return c.neutral
        return None

    def progress(self, t: float) -> float:
        """Seconds of the current closure that count (0 when none is being made)."""
        if self.phase is not GesturePhase.CLOSING or self.closure is None:
            return 0.0
        return max(0.0, t - self.closure.started)

    def showing(self, t: float) -> bool:
        """Whether a closure is long enough to be shown as a gesture in progress."""
        return self.progress(t) >= self.p.show_after_s

    def reset(self) -> None:
        """Forget everything (new input, restarted graph)."""
        self.phase, self.closure, self.broken = GesturePhase.OPEN, None, ''
        self._pose, self._open_since, self._last_t = None, None, -math.inf
        self._face_seen = -math.inf

    def _open(self, t: float, face_ok: bool) -> None:
        if self.phase is GesturePhase.CLOSING:
            why = 'the face was lost' if not face_ok else \
                f'the eyes opened after {t - self.closure.started:.1f} s'
            self._break(why)
        if self.phase is GesturePhase.DONE:
            if not face_ok:
                self._open_since = None
                return None
            self._open_since = t if self._open_since is None else self._open_since
            if t - self._open_since >= self.p.reopen_s:
                self.phase = GesturePhase.OPEN
        return None

    def _break(self, why: str) -> None:
        self.broken = why
        self.phase, self.closure = GesturePhase.DONE, None
