"""Brows taken for eyes: an acquired pair with the user's eyes right below it.

A first pair comes from corner clusters and the generic (astronaut) template. On a face whose
eyes show little against the template, the darkest compact features of the eye band can be
the eyebrows: messi_b (glasses on a darkened face with painted brows) was acquired on its brows,
0.43 eye distances above the irises, on every camera that found it; that pair turns about
another lever than the eyes, and every angle read 25-30 % small (β_p 14.6° at a 20° hold).

What tells an eye from a brow without a template is what an eye shows across it: a dark iris
with bright sclera on both sides, where a brow is dark over its whole length. That horizontal
contrast, on the frame as shot, is measured at the pair and 0.2-0.65 eye distances below it.
Measured on the first pair acquired on 20 face x camera cases (five faces, four cameras): on
the eyes, the two eyes' contrast below (lids, cheeks, glasses rims) sums to at most 0.90 times
theirs at the pair; on messi_b's brows to 2.3 times (the irises under them). BROW_RATIO sits
between. A pair put on the true irises of every face, camera and pose of the set
(test_brows.py) is never moved.

It runs on every acquisition, also a calibrated user's re-acquisition: the user's own neutral
templates matched astro_b's heavy brows on a 15° nod (the pair read α ≈ 0).
"""
from __future__ import annotations

from typing import List, Optional, Tuple

import cv2
import numpy as np

from .eyes import EyePair

BROW_RATIO = 1.5          # contrast below / contrast at, both eyes summed: on brows
MIN_CONTRAST = 8.0        # grey levels: weaker than this below is no eye to move to
_BLUR = 0.1               # box size, eye distances (about an iris diameter's half)
_SIDE = 0.17              # where the sclera is, either side of the iris, eye distances
_BELOW = (0.2, 0.65)      # where the eye is under a brow, eye distances
_AT = 0.1                 # half-size of the window at the pair, and first sideways reach below
_REACH = 0.15             # ... sideways reach below it where straight below has no eyes
_LEVEL = 0.06             # how far from one row the two eyes may be, eye distances


def _across_contrast(gray: np.ndarray, point: np.ndarray, d: float
                     ) -> Optional[Tuple[np.ndarray, int, int]]:
    """Mean of the two sides minus the centre, blurred, around ``point``: (map, x0, y0)."""
    k = max(3, int(round(_BLUR * d)) | 1)
    s = max(2, int(round(_SIDE * d)))
    x0, x1 = int(point[0] - 0.5 * d), int(point[0] + 0.5 * d)
    y0, y1 = int(point[1] - 0.3 * d), int(point[1] + 0.9 * d)
    if x0 < 0 or y0 < 0 or x1 > gray.shape[1] or y1 > gray.shape[0] or x1 - x0 <= 2 * s:
        return None
    box = cv2.blur(gray[y0:y1, x0:x1].astype(np.float32), (k, k))
    out = np.full_like(box, -255.0)
    out[:, s:-s] = 0.5 * (box[:, :-2 * s] + box[:, 2 * s:]) - box[:, s:-s]
    return out, x0, y0


def _window(contrast: Tuple[np.ndarray, int, int], point: np.ndarray, d: float,
            rows: Tuple[float, float], reach: float) -> Tuple[np.ndarray, int, int]:
    """The map within ±reach·d sideways and ``rows`` (eye distances) below ``point``: (w, x, y)."""
    c, x0, y0 = contrast
    ya, yb = int(round(point[1] + rows[0] * d)) - y0, int(round(point[1] + rows[1] * d)) - y0 + 1
    xa, xb = int(round(point[0] - reach * d)) - x0, int(round(point[0] + reach * d)) - x0 + 1
    return c[ya:yb, xa:xb], xa + x0, ya + y0


def eyes_below_brows(gray: np.ndarray, pair: EyePair) -> Optional[EyePair]:
    """The eyes under ``pair`` if it sits on the brows, else None (``gray``: the frame as shot).

    Straight below first (±_AT sideways); where no eye pair is there, ±_REACH: a brow's
    darkest part need not be above its eye. astro_b re-acquired at a 15° nod on a 640x480 skin
    wall had its right point 0.13 eye distances inward of the iris, and under it only the lid
    (8 frames valid with α 14° small). The wider reach alone pulled both eyes of a 23 px pair
    onto its inner corners. The contrast maps are the same for both reaches: made once.
    """
    maps = []
    for point in (pair.right, pair.left):
        contrast = _across_contrast(gray, point, pair.distance)
        if contrast is None:
            return None
        maps.append(contrast)
    for sideways in (_AT, _REACH):
        found = _eyes_below(maps, pair, sideways)
        if found is not None:
            return found
    return None


def _eyes_below(contrasts: List[Tuple[np.ndarray, int, int]], pair: EyePair,
                sideways: float) -> Optional[EyePair]:
    """The eyes within ±``sideways`` eye distances of straight below ``pair``, else None.

    Both eyes are looked for at one depth below the pair (within ±_LEVEL eye distances each),
    where their contrasts sum highest: each alone, messi_b's right eye found the upper rim of
    its glasses 7 px above the left eye's iris, a pair too tilted to be eyes.
    """
    d = pair.distance
    level = int(round(_LEVEL * d))                       # rows either side of the one depth
    reach = np.ones((2 * level + 1, 1), np.uint8)
    maps, below = [], []
    for point, contrast in zip((pair.right, pair.left), contrasts):
        at, _, _ = _window(contrast, point, d, (-_AT, _AT), _AT)
        window = _window(contrast, point, d, _BELOW, sideways)
        maps.append((float(at.max()), window))
        rows = window[0].max(axis=1)                     # best of each row below this eye
        below.append(cv2.dilate(rows.reshape(-1, 1), reach).ravel())   # best within ±_LEVEL
    n = min(len(b) for b in below)
    row = int(np.argmax(below[0][:n] + below[1][:n]))
    found, peaks = [], []
    for _, (window, x0, y0) in maps:
        lo = max(row - level, 0)
        band = window[lo:row + level + 1]
        iy, ix = np.unravel_index(int(np.argmax(band)), band.shape)
        peaks.append(float(band[iy, ix]))
        found.append(np.array([x0 + ix, y0 + lo + iy], float))
    if min(peaks) < MIN_CONTRAST or sum(peaks) < BROW_RATIO * max(sum(m[0] for m in maps), 1.0):
        return None
    return EyePair(found[0], found[1])
