"""Plausibility verdict of every β_p: a wrong pose reported as valid is worse than no pose.

A tracker that has locked onto the wrong thing (an eyebrow, a glasses rim, a board in front of the
face, one eye twice) still produces two points and a finite least-squares angle. Each check below
compares that estimate with something it cannot fake:

* ``eye_distance``: the eye distance against the calibrated one, after the foreshortening cos β
  that the fitted yaw itself implies (a lock on two points of one eye, or on eye and eyebrow,
  gives a distance the angle cannot explain); the range allows the user leaning in or out.
* ``eye_tilt``: the eye pair's slope |Δv / Δu| (a head rolled by more than ~20° is not driving).
* ``face_box``: both eyes inside the face ellipse's width, the midpoint in its upper part.
* ``fit_residual``: RMS misfit of the 2-eye head model, as a fraction of the calibrated eye
  distance (four coordinates, three unknowns: inconsistent points do not fit).
* ``neck_range``: |β| and |α| inside what a seated user turns with both eyes visible.
* ``turn_rate``: change against the last valid estimate within ``rate_window_s``, per second,
  above what a head does. The interval counts as at least ``min_rate_interval_s``: frames that
  reach the node bunched (a starved camera driver or file player stamping them milliseconds
  apart) carry a frame period of motion each, not a turn hundreds of times faster.
* ``flow_disagreement``: β_p against the optical-flow β_f of the same frame, and α_p against
  α_f (independent measurement: corner flow of the whole face, not the eyes).
* ``head_slide``: the skin outline, or the body below the face (core/body_shift.py), following
  the eyes sideways: a slide of the whole head that the two-eye model and the flow both read as a
  turn (core/slide_check.py; each witness armed per user).

A failed check makes the frame's β_p invalid (the gate then stops the chair) and the caller drops
the eye track so the eyes are acquired afresh; counts per reason feed /diagnostics.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from typing import Dict, Optional, Tuple

import numpy as np

from .skin import Ellipse
from .slide_check import SlideCheck, SlideConfig

REASONS = ('eye_distance', 'eye_tilt', 'face_box', 'fit_residual', 'neck_range', 'turn_rate',
           'flow_disagreement', 'head_slide')


@dataclasses.dataclass(frozen=True)
class PlausibilityConfig:
    """Thresholds of the verdict (degrees, seconds, ratios)."""

    eye_distance_low: float = 0.8         # (d / d_neutral) / cos β below this fails
    eye_distance_high: float = 1.35       # ... above this fails
    max_eye_tilt: float = 0.36            # |Δv| / Δu of the pair (tan 20°)
    max_fit_residual: float = 0.05        # RMS px / neutral eye distance
    max_yaw_deg: float = 55.0
    max_pitch_deg: float = 40.0
    max_turn_rate_deg_s: float = 250.0
    rate_window_s: float = 0.5
    min_rate_interval_s: float = 1.0 / 30.0   # one 30-fps frame period: bunched stamps
    max_flow_disagreement_deg: float = 8.0    # |β_p - β_f|, and |α_p - α_f|
    max_slide_ratio: float = 0.7          # outline shift / eye shift above this: a slide


@dataclasses.dataclass(frozen=True)
class Estimate:
    """What the verdict reads from one frame (px, rad, s)."""

    stamp: float
    right: np.ndarray
    left: np.ndarray
    beta: float
    alpha: float
    residual_px: float
    face: Optional[Ellipse]
    outline_x: float = math.nan           # skin region's centre x (px), NaN: not independent
    body_x: float = math.nan              # the body's x below the face (px), NaN: not seen


class Plausibility:
    """Stateful (for the turn rate) verdict; ``counts`` holds failures per reason since start."""

    def __init__(self, config: Optional[PlausibilityConfig] = None) -> None:
        self.config = config or PlausibilityConfig()
        self.counts: Dict[str, int] = collections.Counter({r: 0 for r in REASONS})
        # head_slide's witnesses, armed separately: the skin outline, the body below the face
        self._slides = tuple(SlideCheck(SlideConfig(max_ratio=self.config.max_slide_ratio))
                             for _ in range(2))
        self._last: Optional[Tuple[float, float]] = None      # (stamp, β) of the last valid one

    def reset(self) -> None:
        """Forget the last valid estimate (track lost: the next one has no rate to obey)."""
        self._last = None

    def new_neutral(self) -> None:
        """A new calibration: what was learnt about this user's outline belongs to the old one."""
        for check in self._slides:
            check.forget()

    @property
    def slide_armed(self) -> Optional[bool]:
        """head_slide check: True armed by either witness, False off, None still learning.

        Off when a witness moved with the eyes in the turns and the other has not armed (it may
        have seen nothing: no skin outline on a skin-coloured wall, no body below the face).
        """
        states = tuple(check.armed for check in self._slides)
        if True in states:
            return True
        return False if False in states else None

    def verdict(self, est: Estimate, neutral_distance_px: float) -> Tuple[str, ...]:
        """Reasons ``est`` fails (empty: plausible); a plausible one becomes the rate reference."""
        c = self.config
        failed = []
        d = np.asarray(est.left, float) - np.asarray(est.right, float)
        dist = float(np.hypot(*d))
        fore = max(math.cos(est.beta), 0.2) if math.isfinite(est.beta) else 1.0
        ratio = dist / max(neutral_distance_px, 1e-6) / fore
        if not c.eye_distance_low <= ratio <= c.eye_distance_high:
            failed.append('eye_distance')
        if d[0] <= 0 or abs(d[1]) > c.max_eye_tilt * d[0]:
            failed.append('eye_tilt')
        if est.face is not None and not _inside_face(est.right, est.left, est.face):
            failed.append('face_box')
        if not est.residual_px <= c.max_fit_residual * neutral_distance_px:
            failed.append('fit_residual')
        pitch_ok = not math.isfinite(est.alpha) or abs(math.degrees(est.alpha)) <= c.max_pitch_deg
        if not (abs(math.degrees(est.beta)) <= c.max_yaw_deg and pitch_ok):
            failed.append('neck_range')
        if self._last is not None and 0 < est.stamp - self._last[0] <= c.rate_window_s:
            interval = max(est.stamp - self._last[0], c.min_rate_interval_s)
            rate = abs(math.degrees(est.beta - self._last[1])) / interval
            if rate > c.max_turn_rate_deg_s:
                failed.append('turn_rate')
        mid_x = 0.5 * float(est.right[0] + est.left[0])
        witnesses = tuple(zip(self._slides, (est.outline_x, est.body_x)))
        # every witness sees the frame (each learns from the turns), any one refuses it
        if not failed and any([check.slid(est.beta, mid_x, x, dist) for check, x in witnesses]):
            failed.append('head_slide')
        self._count(failed)
        if not failed:
            self._last = (est.stamp, est.beta)
            for check, x in witnesses:
                check.accepted(est.beta, mid_x, x)
        return tuple(failed)

    def flow_disagreement(self, beta_p: float, beta_f: float, alpha_p: float = math.nan,
                          alpha_f: float = math.nan) -> Tuple[str, ...]:
        """The axes ('beta', 'alpha') on which the eyes and the flow disagree.

        A pair with either angle missing agrees. The pitch matters as much as the yaw: α gates
        the forward speed. Measured on a 320x240 wide angle (astro_b in glasses): as the head
        nodded 15° the eyebrows moved into the eye track's place and the pair read α 0-2°
        (later -20°, the sign wrong) while the flow saw the nod.
        """
        limit = self.config.max_flow_disagreement_deg
        axes = tuple(axis for axis, p, f in (('beta', beta_p, beta_f), ('alpha', alpha_p, alpha_f))
                     if math.isfinite(p) and math.isfinite(f)
                     and abs(math.degrees(p - f)) > limit)
        if axes:
            self._count(['flow_disagreement'])
            self._last = None
        return axes

    def _count(self, reasons) -> None:
        for r in reasons:
            self.counts[r] += 1


def _inside_face(right: np.ndarray, left: np.ndarray, face: Ellipse) -> bool:
    """Both eyes within the face's width, their midpoint between its top and 20 % below centre."""
    half_w = 0.5 * max(face.l2, 1.0) * 1.1
    half_h = 0.5 * max(face.l1, 1.0)
    xs = np.array([right[0], left[0]]) - face.cx
    mid_y = 0.5 * (right[1] + left[1]) - face.cy
    return bool(np.all(np.abs(xs) <= half_w) and -half_h <= mid_y <= 0.2 * half_h)
