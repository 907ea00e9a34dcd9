"""The user's head geometry from the eye-pair trajectory of a turn (per-user calibration).

β_p depends on the head only through ρ = pivot distance / inter-pupillary distance: the eye
midpoint moves sideways by ρ·IPD·sin β while the eye distance shrinks to IPD·cos β, so a head
that turns about its neck with a fixed pivot (a seated user) fixes ρ from the image alone: at a
wrong ρ the foreshortening and the sideways shift of the same frame disagree. A pinhole image of
a head scaled by λ, at λ times the distance, is the same image, so the IPD itself (mm) is not
observable from one camera; it stays the configured value (63 mm, or the user's measured one) and
the pivot distance reported is ρ times it. Every angle (β_p, α_p, the flow's pivot-tied
translation) depends on the ratio only.

The fit uses whatever points the eye localiser follows: if they sit deeper in the head than the
pupils (eyeball centres for a gaze held on the camera), ρ is the one of those points, which is
what the estimator needs.
"""
from __future__ import annotations

import dataclasses
from typing import Optional, Sequence, Tuple

import numpy as np

from .errors import VisionError
from .homography import eye_projection, neutral_eyes

RATIO_RANGE = (1.05, 3.6)     # pivot / IPD searched: 66-227 mm at 63 mm between the pupils
MIN_TURN_DEG = 10.0           # each side of the turn must reach this (else ρ is not observable)
MIN_FRAMES = 8
# A turn counts only where the fitted pitch is within this of the neutral. A turn made with the
# head nodded gave a ratio no head has: the demo drive turns only nodded 15 deg, and messi on a
# 320x240 wide angle (29 px between the pupils, 1 px of foreshortening at 15 deg) was fitted
# ρ 1.14 for 1.67 from a track sliding 2-4 px inward, which read 15 deg turns as 27-29 deg.
LEVEL_DEG = 7.5
# The pupils are at least this fraction of the face outline's width apart (the localiser's face
# ellipse, minor axis): 0.41-0.57 on every face, camera and background of the 3D-head set, and
# IPD / face breadth is about 0.45 in adults. A narrower tracked pair sits inside the pupils.
MIN_PUPILS_PER_FACE_WIDTH = 0.40
FACE_WIDTH = 'face width'     # HeadGeometry.source of the assumed head lengthened for such a pair
# Geometries fitted to the user's own eye track: a calibrate request and --geometry auto keep
# them. FACE_WIDTH only lengthens the assumed lever for a narrow pair: judged afresh, refined.
MEASURED_SOURCES = ('turn', 'refined')


@dataclasses.dataclass(frozen=True)
class HeadGeometry:
    """Head geometry the estimator uses (mm) and where it comes from.

    source: 'assumed' (configured values), 'turn' (calibration turn), 'refined' (offline fit over
    the whole input). frames / turn_deg: frames of the fit and their largest |β| each side.
    """

    eye_distance_mm: float = 63.0
    pivot_behind_mm: float = 100.0
    source: str = 'assumed'
    frames: int = 0
    turn_deg: Tuple[float, float] = (0.0, 0.0)
    residual_px: float = float('nan')
    eye_points_per_face_width: Optional[float] = None   # FACE_WIDTH: neutral pair / face width

    @property
    def ratio(self) -> float:
        """Pivot distance over IPD: the only part of the geometry the image constrains."""
        return self.pivot_behind_mm / self.eye_distance_mm

    def describe(self) -> str:
        """One line for logs and service answers."""
        text = (f'IPD {self.eye_distance_mm:.1f} mm, pivot {self.pivot_behind_mm:.1f} mm behind '
                f'the eyes (ratio {self.ratio:.3f}, {self.source}')
        if self.frames:
            text += (f' from {self.frames} frames, turn {self.turn_deg[0]:+.1f}/'
                     f'{self.turn_deg[1]:+.1f} deg, residual {self.residual_px:.2f} px')
        if self.eye_points_per_face_width is not None:
            text += (f': the eye points {self.eye_points_per_face_width:.2f} face widths apart, '
                     f'a pupil pair at least {MIN_PUPILS_PER_FACE_WIDTH:.2f}')
        return text + ')'


def face_width_geometry(eye_distance_px: float, face_width_px: float, eye_distance_mm: float,
                        pivot_behind_mm: float) -> Optional[HeadGeometry]:
    """The assumed head's lever for a neutral eye pair narrower than any pupil pair; else None.

    β_p reads the midpoint's shift against ρ times the tracked pair's distance, so a pair that
    sits inside the pupils (messi's dark inner eye corners: 0.30-0.36 face widths apart, 0.65-0.74
    of its irises) scales every angle up by the ratio: a 6° nod read 9.7°, a 15° turn 19°, and
    with no calibration turn in the input nothing else corrects it. Such a pair is at least
    MIN_PUPILS_PER_FACE_WIDTH / measured times narrower than the pupils, so the pivot (over the
    tracked points' distance) is lengthened by that much: never more than the face shows, which
    leaves the angles read too small rather than too large where the true pair is wider still.
    """
    if not (face_width_px > 0 and eye_distance_px > 0):     # also False for NaN
        return None
    ratio = eye_distance_px / face_width_px
    if ratio >= MIN_PUPILS_PER_FACE_WIDTH:
        return None
    return HeadGeometry(eye_distance_mm, pivot_behind_mm * MIN_PUPILS_PER_FACE_WIDTH / ratio,
                        FACE_WIDTH, eye_points_per_face_width=ratio)


def _fit_angles(rays: np.ndarray, eyes_rel: np.ndarray, pivot: np.ndarray,
                obs: np.ndarray, iterations: int = 8) -> Tuple[np.ndarray, np.ndarray]:
    """Per-frame (β, α) by vectorised Gauss-Newton for one geometry; returns params, residuals.

    ``obs`` (N, 4): normalised image coordinates (x_r, y_r, x_l, y_l); depth fixed (no tz).
    """
    n = obs.shape[0]
    params = np.zeros((n, 2))
    step = 1e-5
    for _ in range(iterations):
        pred = eye_projection(eyes_rel, pivot, params[:, 0], params[:, 1])
        jac = np.empty((n, 4, 2))
        for j in range(2):
            d = params.copy()
            d[:, j] += step
            jac[:, :, j] = (eye_projection(eyes_rel, pivot, d[:, 0], d[:, 1]) - pred) / step
        res = obs - pred
        jtj = np.einsum('nij,nik->njk', jac, jac) + 1e-12 * np.eye(2)
        jtr = np.einsum('nij,ni->nj', jac, res)
        params = np.clip(params + np.linalg.solve(jtj, jtr[..., None])[..., 0], -1.2, 1.2)
    return params, obs - eye_projection(eyes_rel, pivot, params[:, 0], params[:, 1])


def fit_geometry(right_px: np.ndarray, left_px: np.ndarray, k: np.ndarray,
                 neutral: Tuple[np.ndarray, np.ndarray], eye_distance_mm: float = 63.0,
                 source: str = 'turn', min_turn_deg: float = MIN_TURN_DEG
                 ) -> Optional[HeadGeometry]:
    """ρ (and so the pivot) that makes the turn's foreshortening agree with its midpoint shift.

    The geometry, or None when the track cannot give one (:func:`fit_geometry_or_why` says why).
    """
    return fit_geometry_or_why(right_px, left_px, k, neutral, eye_distance_mm, source,
                               min_turn_deg)[0]


def fit_geometry_or_why(right_px: np.ndarray, left_px: np.ndarray, k: np.ndarray,
                        neutral: Tuple[np.ndarray, np.ndarray], eye_distance_mm: float = 63.0,
                        source: str = 'turn', min_turn_deg: float = MIN_TURN_DEG
                        ) -> Tuple[Optional[HeadGeometry], str]:
    """:func:`fit_geometry`, with the reason when it refuses ('' when it fits).

    Args:
        right_px: (N, 2) measured right eye positions over the turn (px).
        left_px: (N, 2) the left eye's, same frames.
        k: intrinsics of those frames.
        neutral: the neutral (β = 0) right and left eye (px).
        eye_distance_mm: the IPD the pivot distance is expressed with.
        source: what the geometry is labelled as coming from ('turn', 'refined').
        min_turn_deg: how far the turn must reach each way.

    Refuses when the track has fewer than MIN_FRAMES frames, when the best ratio sits at the
    edge of RATIO_RANGE (no pivot in reach explains the points: not two points of one rigid
    head) or when the turn does not reach ``min_turn_deg`` on both sides, with the head level
    (LEVEL_DEG) too. The reasons differ in what the user should do (turn further, turn without
    nodding, or let the eyes be found again), so a log or a service answer must not give one
    for the other.
    """
    k = np.asarray(k, float)
    right_px, left_px = np.atleast_2d(right_px).astype(float), np.atleast_2d(left_px).astype(float)
    good = np.isfinite(right_px).all(axis=1) & np.isfinite(left_px).all(axis=1)
    right_px, left_px = right_px[good], left_px[good]
    if len(right_px) < MIN_FRAMES:
        return None, (f'{len(right_px)} frame(s) with both eyes measured, '
                      f'at least {MIN_FRAMES} needed')
    kinv = np.linalg.inv(k)

    def normalised(px: np.ndarray) -> np.ndarray:
        h = np.column_stack([px, np.ones(len(px))]) @ kinv.T
        return h[:, :2] / h[:, 2:3]

    obs = np.hstack([normalised(right_px), normalised(left_px)])
    eyes = neutral_eyes(np.asarray(neutral[0], float), np.asarray(neutral[1], float), k, 1.0)

    def cost(ratio: float) -> Tuple[float, np.ndarray, np.ndarray]:
        pivot = eyes.mean(axis=0) + np.array([0.0, 0.0, ratio])
        params, res = _fit_angles(eyes, eyes - pivot, pivot, obs)
        return float(np.sum(res ** 2)), params, res

    lo, hi = RATIO_RANGE
    grid = np.linspace(lo, hi, 27)
    costs = [cost(r)[0] for r in grid]
    i = int(np.argmin(costs))
    if i in (0, len(grid) - 1):
        return None, (f'no pivot {lo * eye_distance_mm:.0f}-{hi * eye_distance_mm:.0f} mm behind '
                      'the eyes explains the tracked points (not the two eyes of one head?)')
    a, b = grid[i - 1], grid[i + 1]
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(30):                          # golden-section refinement inside the bracket
        c, d = b - golden * (b - a), a + golden * (b - a)
        if cost(c)[0] < cost(d)[0]:
            b = d
        else:
            a = c
    ratio = 0.5 * (a + b)
    _, params, res = cost(ratio)
    beta = np.degrees(params[:, 0])
    turn = (float(beta.max()), float(beta.min()))
    level = np.abs(np.degrees(params[:, 1])) <= LEVEL_DEG
    level_turn = (float(beta[level].max()), float(beta[level].min())) if level.any() else (0., 0.)
    if turn[0] < min_turn_deg or turn[1] > -min_turn_deg:
        return None, (f'the turn reached {turn[0]:+.1f} / {turn[1]:+.1f} deg, '
                      f'{min_turn_deg:.0f} deg each way needed')
    if level_turn[0] < min_turn_deg or level_turn[1] > -min_turn_deg:
        return None, (f'the turn made with the head level (pitch within {LEVEL_DEG:g} deg) '
                      f'reached {level_turn[0]:+.1f} / {level_turn[1]:+.1f} deg, '
                      f'{min_turn_deg:.0f} deg each way needed (a nodded turn gives no pivot)')
    focal = float(np.sqrt(k[0, 0] * k[1, 1]))
    rms = float(np.sqrt(np.mean(res ** 2))) * focal
    return HeadGeometry(eye_distance_mm, ratio * eye_distance_mm, source, int(len(obs)), turn,
                        rms), ''


class TurnCollector:
    """Eye pairs of a calibration turn: left, right and back to the front.

    The live node feeds every measured eye pair with the β_p it produced under the current
    geometry, only to know when the turn is done: both sides past ``target_deg`` and the head
    back within a third of it. The fit itself does not use those angles.
    """

    def __init__(self, target_deg: float = 15.0, max_frames: int = 900) -> None:
        if not target_deg > MIN_TURN_DEG:
            raise VisionError(f'target_deg must exceed {MIN_TURN_DEG}')
        self.target = float(np.radians(target_deg))
        self.max_frames = max_frames
        self.right: list = []
        self.left: list = []
        self._reach = [0.0, 0.0]
        self._last = 0.0

    def add(self, right: np.ndarray, left: np.ndarray, beta: float) -> None:
        """One measured eye pair (px) and the β_p (rad) it gave under the current geometry."""
        if len(self.right) >= self.max_frames or not np.isfinite(beta):
            return
        self.right.append(np.asarray(right, float))
        self.left.append(np.asarray(left, float))
        self._reach = [max(self._reach[0], beta), min(self._reach[1], beta)]
        self._last = beta

    @property
    def complete(self) -> bool:
        """Both sides turned past the target and the head is back near the front."""
        return (self._reach[0] >= self.target and self._reach[1] <= -self.target
                and abs(self._last) <= self.target / 3.0) or len(self.right) >= self.max_frames

    def arrays(self) -> Tuple[np.ndarray, np.ndarray]:
        """The right and left eye positions collected, (N, 2) each."""
        return np.array(self.right).reshape(-1, 2), np.array(self.left).reshape(-1, 2)


def refine_over_track(track: Sequence[Tuple[np.ndarray, np.ndarray]], k: Optional[np.ndarray],
                      neutral: Tuple[np.ndarray, np.ndarray], eye_distance_mm: float
                      ) -> Tuple[Optional[HeadGeometry], str]:
    """Offline refinement: the same fit over every measured eye pair of an input (and why not)."""
    if not track:
        return None, 'no frame with both eyes measured'
    if k is None:
        return None, 'no intrinsics'
    right = np.array([t[0] for t in track], float)
    left = np.array([t[1] for t in track], float)
    return fit_geometry_or_why(right, left, k, neutral, eye_distance_mm, source='refined')
