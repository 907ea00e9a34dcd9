"""Offline confirmation of a fresh eye track by the frames after it (headchair_estimate only).

Live, a fresh eye track (after acquisition, an occlusion, the face coming back) reports nothing
until ``confirm_frames`` estimates in a row passed the plausibility verdict: the first frames of
a lock on a brow or a glasses rim are the ones most often wrong, and a chair must not act on
them. Offline there is no chair and the following frames are already on disk, so the held
frames can be judged by the same rule without the wait: once the run is confirmed they are
written with the estimate they had, provided it agrees with the confirming frame's within
``agreement_deg`` (a held frame and the next one can both pass the verdict and still disagree by
20° when the head comes back into view sideways, measured); if the run breaks first, or they
disagree, they stay empty, as live. Every re-acquisition of a recording otherwise cost
``confirm_frames - 1`` frames of estimates (4.7 % of the face-visible frames of the multi-face
test set, measured). vision_node stays causal.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple

Row = Dict[str, float]


class LookaheadConfirmation:
    """Holds the rows of unconfirmed frames until the track is confirmed or broken."""

    def __init__(self, agreement_deg: float = 2.0) -> None:
        self.agreement_deg = agreement_deg
        self._held: List[Tuple[Row, Row]] = []     # (as written live, with its own estimate)

    def push(self, row: Row, pending: Optional[Tuple[float, float]]) -> List[Row]:
        """One frame's row and its unconfirmed (β_p, α_p) in rad; returns the rows to write.

        A held frame gets its own β_p, and the same value as fused β and α_p as α: what the
        fusion starts from on a fresh track (its drift reset); β_f stays as computed.
        """
        if pending is not None and all(math.isfinite(v) for v in pending):
            filled = dict(row, beta_p_deg=math.degrees(pending[0]),
                          beta_deg=math.degrees(pending[0]), alpha_deg=math.degrees(pending[1]))
            self._held.append((row, filled))
            return []
        beta = row.get('beta_p_deg', math.nan)
        out = [filled if abs(filled['beta_p_deg'] - beta) <= self.agreement_deg else live
               for live, filled in self._held]        # NaN (not confirmed) compares False
        self._held = []
        return out + [row]

    def flush(self) -> List[Row]:
        """End of input: held frames were never confirmed, so they stay as written live."""
        out = [live for live, _ in self._held]
        self._held = []
        return out
