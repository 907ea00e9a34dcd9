"""The body below the face as a second witness of a sideways slide (for the head_slide check).

The skin outline tells a slide of the whole head from a turn (slide_check.py), but on a
skin-coloured wall the face is found by Haar and there is no outline independent of the eyes:
the first frame of a head leaving the frame sideways read as a valid 11° turn there (measured,
messi at 10 fps, 16 mm in one frame). The neck and shoulders below the face are such a witness
on any background: the head turns on them and they stay put, the user leans or slides and they
move with the eyes. Their sideways shift against the neutral view is the lag that best aligns
two column profiles (mean grey level of each column of a band below the face, differentiated so
that edges count, not shading), found by normalized correlation. Measured on the rendered
torso: 0.00-0.08 px while the head turns 15° (eyes 8 px), 5.0 px for the eyes' 5.1 px in a slide,
correlation 0.8-0.9. A 1-D profile costs microseconds where a 2-D phase correlation of the band
took 0.3-0.6 ms.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Tuple

import cv2
import numpy as np

from .skin import Ellipse


@dataclasses.dataclass(frozen=True)
class BodyConfig:
    """Where the band is (face heights l1 / widths l2 from the face centre) and what counts."""

    top: float = 0.6               # band top below the face centre (l1): under the chin
    bottom: float = 2.2            # band bottom (l1): neck and shoulders
    half_width: float = 1.5        # band half width (l2)
    max_lag: float = 0.25          # largest shift looked for, as a fraction of the band width
    min_correlation: float = 0.5   # a weaker best match: the body cannot be told (NaN)
    min_margin: float = 0.05       # the best lag must beat every lag beyond its own peak by this
    min_rows: int = 8              # a band clipped by the image bottom to fewer rows: NaN
    min_columns: int = 32
    neutral_deg: float = 2.0       # the reference view is taken at a |β| below this


class BodyShift:
    """Stateful: the neutral band's place and profile, taken at the first near-neutral frame."""

    def __init__(self, config: Optional[BodyConfig] = None) -> None:
        self.config = config or BodyConfig()
        self._box: Optional[Tuple[int, int, int, int]] = None
        self._profile: Optional[np.ndarray] = None

    def forget(self) -> None:
        """A new neutral: the next near-neutral frame gives the reference view."""
        self._box = self._profile = None

    def measure(self, gray: np.ndarray, face: Optional[Ellipse], beta: float) -> float:
        """Image x (px) of the body: the band's centre plus its shift since the neutral view.

        NaN when it cannot be told: no reference yet (and this frame is not near neutral), no
        band inside the image, or no clear best lag (a uniform sweater, the band occluded).
        """
        c = self.config
        if self._box is None:
            if face is None or not abs(math.degrees(beta)) < c.neutral_deg:
                return math.nan
            box = self._band(gray.shape, face)
            if box is None:
                return math.nan
            self._box, self._profile = box, _profile(gray, box)
            return 0.5 * (box[0] + box[2])
        x0, _, x1, _ = self._box
        lag = _best_lag(self._profile, _profile(gray, self._box), c.max_lag, c.min_correlation,
                        c.min_margin)
        return 0.5 * (x0 + x1) + lag

    def _band(self, shape: Tuple[int, ...], face: Ellipse) -> Optional[Tuple[int, int, int, int]]:
        c = self.config
        h, w = shape[:2]
        x0 = max(int(face.cx - c.half_width * face.l2), 0)
        x1 = min(int(face.cx + c.half_width * face.l2), w)
        y0 = max(int(face.cy + c.top * face.l1), 0)
        y1 = min(int(face.cy + c.bottom * face.l1), h)
        if y1 - y0 < c.min_rows or x1 - x0 < c.min_columns:
            return None
        return x0, y0, x1, y1


def _blur_px(columns: int) -> float:
    """The profile's smoothing (px): one per 160 columns of band, at least one."""
    return max(1.0, columns / 160.0)


def _profile(gray: np.ndarray, box: Tuple[int, int, int, int]) -> np.ndarray:
    """Differentiated column means of the band: (width - 1,) float64."""
    x0, y0, x1, y1 = box
    mean = cv2.reduce(gray[y0:y1, x0:x1], 0, cv2.REDUCE_AVG, dtype=cv2.CV_64F)
    sigma = _blur_px(x1 - x0)
    mean = cv2.GaussianBlur(mean, (0, 0), sigmaX=sigma, sigmaY=1e-3,
                            borderType=cv2.BORDER_REPLICATE).ravel()
    return np.diff(mean)


def lag_correlation(a: np.ndarray, b: np.ndarray, max_lag: int) -> np.ndarray:
    """Pearson correlation of a[i] with b[i + d] over their overlap, for d = -max_lag..max_lag.

    The whole overlap counts (a template cut from the middle of the band loses the edges near
    its sides, the shoulders); all lags at once from one cross-correlation and cumulative sums.
    """
    n = len(a)
    d = np.arange(-max_lag, max_lag + 1)
    m = n - np.abs(d)
    cross = np.correlate(b, a, mode='full')[n - 1 + d]        # sum over i of a[i] b[i + d]
    ca, cb = np.concatenate([[0.0], np.cumsum(a)]), np.concatenate([[0.0], np.cumsum(b)])
    qa, qb = np.concatenate([[0.0], np.cumsum(a * a)]), np.concatenate([[0.0], np.cumsum(b * b)])
    a0, a1 = np.maximum(-d, 0), n - np.maximum(d, 0)            # a's overlap [a0, a1)
    b0, b1 = np.maximum(d, 0), n - np.maximum(-d, 0)            # b's overlap [b0, b1)
    sa, sb = ca[a1] - ca[a0], cb[b1] - cb[b0]
    va = qa[a1] - qa[a0] - sa * sa / m
    vb = qb[b1] - qb[b0] - sb * sb / m
    with np.errstate(invalid='ignore', divide='ignore'):
        return (cross - sa * sb / m) / np.sqrt(va * vb)


def _best_lag(reference: np.ndarray, current: np.ndarray, max_lag: float,
              min_correlation: float, min_margin: float = 0.0) -> float:
    """Sub-pixel shift (px) of ``current`` against ``reference``, NaN without a clear best.

    Clear: the peak reaches ``min_correlation`` and beats every lag outside its own width (two
    blur widths either side) by ``min_margin``. On a noisy wall the curve can be flat (astro_b
    at 640x480: 0.79-0.83 over ±22 px, the lag jumping ±20 px between frames, and a pitched 15°
    turn was refused as a slide). Measured on the five faces and four cameras of the set (±15°
    turns, 16 and 40 mm slides, a pitched turn in dim light): the lags the margin turns into
    NaN were all wrong (4.7-31 px off, margins 0.00-0.05); the lags it keeps are unchanged.
    """
    lag = int(max_lag * len(reference))
    if lag < 1:
        return math.nan
    score = lag_correlation(reference, current, lag)
    if not np.all(np.isfinite(score)):
        return math.nan
    k = int(np.argmax(score))
    if score[k] < min_correlation:
        return math.nan
    outside = np.abs(np.arange(len(score)) - k) > 2.0 * _blur_px(len(reference) + 1)
    if outside.any() and score[k] - score[outside].max() < min_margin:
        return math.nan
    sub = 0.0
    if 0 < k < len(score) - 1:
        den = score[k - 1] - 2.0 * score[k] + score[k + 1]
        sub = float(np.clip(0.5 * (score[k - 1] - score[k + 1]) / den, -0.5, 0.5)) if den < 0 \
            else 0.0
    return k + sub - lag
