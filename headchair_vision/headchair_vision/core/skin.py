"""Face localization by skin colour (paper §2.1, steps 1-4).

Light compensation is histogram equalization of the luminance Y of Eq. 1 only. Measured on the
renders (docs/vision.md): equalizing B, G and R independently, the other reading of "equalize the
input image", lets the background decide the face colour: on a plain wall the face ends at the top
of every channel's range and the skin region vanishes (0 of 3 gains found). Equalizing Y leaves
Cr/Cb, and therefore the skin mask, exactly unchanged; that is fine, because the Cr/Cb thresholds
are already insensitive to a global gain (chroma offsets scale with the gain and skin stays inside
130..170 / 70..127 for gains 0.6-1.4). The equalized Y is what the corner detector and the eye
templates read, where contrast normalization is what matters.
"""
from __future__ import annotations

import dataclasses
from typing import Optional, Tuple

import cv2
import numpy as np

from .errors import FrameError

# Paper Eq. 1 as a 3x4 affine on (B, G, R) with the usual +128 chroma offset for 8-bit images.
# The paper prints -0.018 for the B weight of Cr; chroma rows must sum to zero (a grey pixel has no
# chroma) and BT.601 gives -0.081, so -0.018 is a transposition typo: we use -0.081.
_BGR_TO_YCBCR = np.array([
    [0.114, 0.587, 0.299, 0.0],        # Y  = 0.299 R + 0.587 G + 0.114 B
    [0.500, -0.332, -0.169, 128.0],    # Cb = -0.169 R - 0.332 G + 0.500 B
    [-0.081, -0.419, 0.500, 128.0],    # Cr = 0.500 R - 0.419 G - 0.081 B
], np.float32)

CR_RANGE = (130, 170)   # paper: 130 < Cr < 170 (exclusive)
CB_RANGE = (70, 127)    # paper: 70 < Cb < 127 (exclusive)


def check_bgr(frame: np.ndarray) -> None:
    """Raise FrameError unless ``frame`` is a non-empty HxWx3 uint8 image."""
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or frame.ndim != 3 \
            or frame.shape[2] != 3 or frame.shape[0] < 8 or frame.shape[1] < 8:
        shape = getattr(frame, 'shape', None)
        raise FrameError(f'expected an HxWx3 uint8 BGR image (>= 8x8), got {shape}')


def equalize_channels(bgr: np.ndarray) -> np.ndarray:
    """Light compensation for the skin test: histogram-equalize B, G and R independently."""
    check_bgr(bgr)
    return cv2.merge([cv2.equalizeHist(c) for c in cv2.split(bgr)])


def equalized_luminance(bgr: np.ndarray) -> np.ndarray:
    """Light compensation: the histogram-equalized luminance Y (Eq. 1) for corners and templates."""
    check_bgr(bgr)
    return cv2.equalizeHist(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))


def to_ycbcr(bgr: np.ndarray) -> np.ndarray:
    """RGB -> YCbCr by Eq. 1 (channels Y, Cb, Cr; uint8, chroma offset 128)."""
    check_bgr(bgr)
    return cv2.transform(bgr, _BGR_TO_YCBCR)


def skin_mask(ycbcr: np.ndarray) -> np.ndarray:
    """Skin pixels by the paper's thresholds 130 < Cr < 170 and 70 < Cb < 127 (uint8 0/255)."""
    lo = np.array([0, CB_RANGE[0] + 1, CR_RANGE[0] + 1], np.uint8)
    hi = np.array([255, CB_RANGE[1] - 1, CR_RANGE[1] - 1], np.uint8)
    return cv2.inRange(ycbcr, lo, hi)


def largest_region(mask: np.ndarray) -> Optional[np.ndarray]:
    """The largest 8-connected region of ``mask`` (uint8 0/255), or None if the mask is empty."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return np.where(labels == best, np.uint8(255), np.uint8(0))


# A torso under the neck: the region widens below its narrowest row to this many times the
# widest row above it, and the neck is at most NECK_WAIST times that width; above the neck a
# head, taller than wide, and below it a body that runs out of the frame's bottom (messi on a
# red shirt in dim light at 640x480: head 100-120 px wide, neck 70-80, shoulders 230-350;
# without the last two tests a skin-coloured disc of the background touching the astronaut's
# hair, 36 px wide over its 68 px face, was taken for the head).
TORSO_WIDENING, NECK_WAIST = 1.5, 0.8


def head_of_region(region: np.ndarray) -> np.ndarray:
    """The region cut below the neck where a torso hangs from it; else the region itself.

    A red or brown shirt in dim light is skin to Eq. 1's thresholds, and through the neck it joins
    the face into one region whose moments ellipse is the whole upper body: its eye band then
    misses the eyes, and the eyes found are refused as outside that face. Row widths tell the
    two apart: a head widens, narrows to the neck and, on such a shirt, widens again past the
    head's width down to the frame's edge. A head over a neck alone, a wall, a hand or a
    background blob touching the hair are left whole.
    """
    if not region[-2:].any():                      # a torso runs out of the frame's bottom
        return region
    widths = cv2.reduce(region, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32F).ravel() / 255.0
    rows = int(np.count_nonzero(widths))
    if rows < 8:
        return region
    k = max(1, rows // 40)                          # speckle of a noisy mask along the rows
    widths = np.convolve(widths, np.ones(2 * k + 1, np.float32) / (2 * k + 1), mode='same')
    above = np.maximum.accumulate(widths)
    below = np.maximum.accumulate(widths[::-1])[::-1]
    waist = (widths < NECK_WAIST * above) & (below > TORSO_WIDENING * above) \
        & (above >= 0.2 * float(widths.max()))
    if not waist.any():
        return region
    neck = int(np.flatnonzero(waist)[np.argmin(widths[waist])])
    top = int(np.flatnonzero(widths > 0)[0])
    if neck - top < above[neck]:                   # what hangs from the neck is no head
        return region
    ends = np.flatnonzero(~waist[neck:])           # the shoulders begin: keep the neck, as
    cut = neck + int(ends[0]) if ends.size else widths.size   # a head over a neck alone has it
    head = region.copy()
    head[cut:] = 0
    return largest_region(head) if head.any() else region


@dataclasses.dataclass(frozen=True)
class Ellipse:
    """Face ellipse: centroid (px), full axis lengths L1 >= L2 (px), major-axis angle (rad)."""

    cx: float
    cy: float
    l1: float
    l2: float
    angle: float
    area: float = 0.0

    def bbox(self, width: int, height: int, scale: float = 1.0) -> Tuple[int, int, int, int]:
        """Axis-aligned box (x0, y0, x1, y1) around the ellipse, clipped to the image."""
        r = 0.5 * self.l1 * scale
        x0, y0 = int(max(0, self.cx - r)), int(max(0, self.cy - r))
        x1, y1 = int(min(width, self.cx + r + 1)), int(min(height, self.cy + r + 1))
        return x0, y0, x1, y1

    def mask(self, shape: Tuple[int, int], scale: float = 1.0) -> np.ndarray:
        """Return the filled ellipse as a uint8 0/255 mask of the given image shape."""
        out = np.zeros(shape[:2], np.uint8)
        axes = (max(1, int(0.5 * self.l1 * scale)), max(1, int(0.5 * self.l2 * scale)))
        cv2.ellipse(out, (int(round(self.cx)), int(round(self.cy))), axes,
                    float(np.degrees(self.angle)), 0, 360, 255, -1)
        return out


def ellipse_from_moments(region: np.ndarray) -> Optional[Ellipse]:
    """Ellipse with the region's centroid and second moments (uniform ellipse: μ20/m00 = a²/4)."""
    m = cv2.moments(region, binaryImage=True)
    if m['m00'] <= 0:
        return None
    cx, cy = m['m10'] / m['m00'], m['m01'] / m['m00']
    cov = np.array([[m['mu20'], m['mu11']], [m['mu11'], m['mu02']]]) / m['m00']
    evals, evecs = np.linalg.eigh(cov)
    l2, l1 = 4.0 * np.sqrt(np.maximum(evals, 0.0))
    major = evecs[:, 1]
    return Ellipse(cx, cy, float(l1), float(l2), float(np.arctan2(major[1], major[0])), m['m00'])


def decimated(bgr: np.ndarray, k: int) -> np.ndarray:
    """Every k-th pixel of every k-th row (``bgr[::k, ::k]``), as a contiguous image.

    Where k divides both sides OpenCV's nearest-neighbour resize picks exactly those pixels, at
    a quarter of the cost of numpy's strided copy (0.02 vs 0.1 ms at 640x480, k = 4).
    """
    if k <= 1:
        return bgr
    h, w = bgr.shape[:2]
    if h % k == 0 and w % k == 0:
        return cv2.resize(bgr, (w // k, h // k), interpolation=cv2.INTER_NEAREST)
    return np.ascontiguousarray(bgr[::k, ::k])


def skin_face(bgr: np.ndarray, downscale: int = 1,
              equalize: str = 'y') -> Tuple[Optional[Ellipse], np.ndarray]:
    """Steps 1-4: equalization, Eq. 1, thresholds, largest region, moments ellipse (full-res px).

    The largest region is first cut at the neck where a skin-coloured shirt joined it
    (:func:`head_of_region`).

    ``equalize`` is 'y' (default: the chroma used here is untouched), 'rgb' (per channel, for the
    comparison in the docs) or 'none'. ``downscale`` > 1 segments a decimated image (the ellipse is
    only a coarse ROI; this is most of the per-frame cost at 640x480); the ellipse is returned in
    full-resolution pixels, the region mask at the decimated resolution.
    """
    check_bgr(bgr)
    small = decimated(bgr, downscale)
    if equalize == 'rgb':
        small = equalize_channels(small)
    elif equalize not in ('y', 'none'):
        raise ValueError(f"equalize must be 'y', 'rgb' or 'none', got {equalize!r}")
    region = largest_region(skin_mask(to_ycbcr(small)))
    if region is None:
        return None, np.zeros(small.shape[:2], np.uint8)
    region = head_of_region(region)
    e = ellipse_from_moments(region)
    if e is None or downscale == 1:
        return e, region
    k = float(downscale)
    off = (k - 1.0) / 2.0
    return (Ellipse(e.cx * k + off, e.cy * k + off, e.l1 * k, e.l2 * k, e.angle, e.area * k * k),
            region)


def plausible_face(e: Optional[Ellipse], width: int, height: int,
                   previous: Optional[Ellipse] = None) -> bool:
    """Is a skin ellipse face-like: size, upright elongation, fill and no jump from the last face.

    Skin-coloured backgrounds (wood, walls, a hand) produce regions that are too big, too flat,
    lying sideways, sparse inside their ellipse, or jump across the image between frames.
    """
    if e is None:
        return False
    frame_area = float(width * height)
    ellipse_area = np.pi * e.l1 * e.l2 / 4.0
    if not 0.004 * frame_area <= ellipse_area <= 0.45 * frame_area:
        return False
    if e.l2 <= 0 or not 1.0 <= e.l1 / e.l2 <= 2.6:
        return False
    if abs(abs(np.degrees(e.angle)) - 90.0) > 40.0 and e.l1 / e.l2 > 1.25:
        return False                     # elongated but lying sideways: not a head
    if e.area < 0.5 * ellipse_area:
        return False                     # scattered pixels, not one blob
    if previous is not None:
        jump = np.hypot(e.cx - previous.cx, e.cy - previous.cy)
        if jump > 0.6 * max(previous.l1, 1.0):
            return False
    return True
