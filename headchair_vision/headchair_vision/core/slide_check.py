"""Tell a sideways slide of the whole head from a turn, for the plausibility verdict.

The two-eye model (paper Eq. 17-21) reads any sideways move of the eye midpoint as a turn about
the neck pivot, and the optical flow is solved about the same pivot, so a user leaning sideways
in the chair is reported as turning (measured: 60 mm in 1.5 s read as a valid 26.7° turn). The
face outline tells them apart on a real head: in a turn the eyes swing in front of the pivot
while the skin region's centre stays nearly put (0.01-0.34 of the eyes' shift on the rendered 3D
heads), in a slide the outline moves with the eyes (0.86-0.92). A flat photo card turning about
the pivot moves its outline with its eyes too, so the check first learns from the user's own
first turns (the calibration turn of the protocol) whether this face's outline stays put; only
then does a frame whose outline follows its eyes fail as 'head_slide'. Without a skin outline
independent of the eyes (a Haar box carried with the eyes) there is nothing to judge.
"""
from __future__ import annotations

import dataclasses
import math
from typing import List, Optional, Tuple


@dataclasses.dataclass(frozen=True)
class SlideConfig:
    """Thresholds (eye-midpoint shifts in eye distances, outline/eye shift ratios)."""

    min_shift: float = 0.15          # judge only frames whose eyes moved this far from neutral
    learn_frames: int = 6            # turn frames that decide whether the outline stays put
    head_ratio: float = 0.5          # learnt median below this: a head, the check is armed
    max_ratio: float = 0.7           # armed: an outline following its eyes by more is a slide
    neutral_deg: float = 2.0         # |β| below this refreshes the neutral reference
    reference_gain: float = 0.3      # weight of each such frame in the reference


class SlideCheck:
    """Stateful: the neutral reference and what the user's turns taught (``armed``)."""

    def __init__(self, config: Optional[SlideConfig] = None) -> None:
        self.config = config or SlideConfig()
        self._reference: Optional[Tuple[float, float]] = None   # (eye midpoint x, outline x)
        self._ratios: List[float] = []
        self.armed: Optional[bool] = None        # None: still learning from the user's turns

    def forget(self) -> None:
        """A new neutral (calibration): learn again from the turns that follow it."""
        self._reference, self._ratios, self.armed = None, [], None

    def slid(self, beta: float, mid_x: float, outline_x: float, eye_distance: float) -> bool:
        """Whether this frame's β is a slide read as a turn (False when it cannot tell)."""
        c = self.config
        if not (math.isfinite(outline_x) and math.isfinite(beta)) or self._reference is None:
            return False
        shift = mid_x - self._reference[0]
        if abs(shift) < c.min_shift * eye_distance:
            return False
        ratio = (outline_x - self._reference[1]) / shift
        if self.armed is None:
            self._ratios.append(ratio)
            if len(self._ratios) >= c.learn_frames:
                self._ratios.sort()
                self.armed = self._ratios[len(self._ratios) // 2] < c.head_ratio
            return False
        return bool(self.armed and ratio > c.max_ratio)

    def accepted(self, beta: float, mid_x: float, outline_x: float) -> None:
        """A frame that passed the verdict: near neutral, it refreshes the reference."""
        c = self.config
        if not (math.isfinite(outline_x) and abs(math.degrees(beta)) < c.neutral_deg):
            return
        if self._reference is None:
            self._reference = (mid_x, outline_x)
            return
        g = c.reference_gain
        self._reference = (self._reference[0] + g * (mid_x - self._reference[0]),
                           self._reference[1] + g * (outline_x - self._reference[1]))
