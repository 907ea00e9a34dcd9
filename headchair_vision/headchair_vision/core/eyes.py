"""Eye features inside the face ROI (paper §2.1, step 5: corners, K-means, normalized correlation).

Corner strength (Eq. 2-3) is OpenCV's ``cornerMinEigenVal`` with a 5x5 block and a 3x3 Sobel
aperture. OpenCV scales the derivatives by 1 / (2^(ksize-1) · block · 255) = 1/5100 before summing,
while the paper's threshold of 100 applies to the raw sum of products of per-pixel intensity
gradients (grey levels/px). A 3x3 Sobel returns 8x that gradient, so
λ_paper = λ_opencv · 5100² / 8² and the paper's 100 is λ_opencv ≈ 2.46e-4 (``paper_to_opencv``).
"""
from __future__ import annotations

import dataclasses
from typing import List, Optional, Tuple

import cv2
import numpy as np

from .skin import Ellipse

CORNER_BLOCK = 5          # paper: region Q of 5x5 pixels
SOBEL_APERTURE = 3
FEW_CORNERS = 8           # fewer in the eye band: acquisition looks again, band equalized
# 1 / (2^(ksize-1) * block * 255): OpenCV's derivative scale for 8-bit input.
_OPENCV_SCALE = 1.0 / (2 ** (SOBEL_APERTURE - 1) * CORNER_BLOCK * 255.0)
_SOBEL_GAIN = 8.0         # 3x3 Sobel of a unit ramp


def paper_to_opencv(threshold: float) -> float:
    """Convert a min-eigenvalue threshold in the paper's units (sum of grey-level² gradients)."""
    return threshold * (_OPENCV_SCALE * _SOBEL_GAIN) ** 2


def min_eigenvalue(gray: np.ndarray) -> np.ndarray:
    """Smaller eigenvalue of C_p (Eq. 2-3) at every pixel, in the paper's units."""
    lam = cv2.cornerMinEigenVal(gray, CORNER_BLOCK, ksize=SOBEL_APERTURE)
    return lam / np.float32((_OPENCV_SCALE * _SOBEL_GAIN) ** 2)


def corner_points(gray: np.ndarray, roi_mask: np.ndarray, threshold: float = 100.0,
                  max_points: int = 400, min_points: int = 8,
                  relative: float = 0.1) -> np.ndarray:
    """Pixels whose min eigenvalue exceeds ``threshold`` inside ``roi_mask``: (N, 2) float32 x, y.

    Local maxima only (3x3 dilation), strongest ``max_points`` kept, so K-means sees features,
    not every pixel of a strong edge. The paper's absolute threshold suits a large, contrasted
    face; a small or dark-skinned one (eyes 23 px apart at 700 mm, measured) may have no corner
    above it, so with fewer than ``min_points`` the bar drops to ``relative`` x the strongest
    corner of the region (as goodFeaturesToTrack's quality level) where that is lower.
    """
    lam = cv2.cornerMinEigenVal(gray, CORNER_BLOCK, ksize=SOBEL_APERTURE)
    peak = lam >= cv2.dilate(lam, np.ones((3, 3), np.uint8))
    inside = peak & (roi_mask > 0)
    bar = paper_to_opencv(threshold)
    keep = (lam > bar) & inside
    if np.count_nonzero(keep) < min_points and inside.any():    # never above the paper's bar
        bar = min(bar, relative * float(lam[inside].max()))
        keep = (lam > bar) & inside
    ys, xs = np.nonzero(keep)
    if len(xs) > max_points:
        top = np.argpartition(lam[ys, xs], -max_points)[-max_points:]
        ys, xs = ys[top], xs[top]
    return np.column_stack([xs, ys]).astype(np.float32)


# Pixels of grey level a kept corner depends on, beyond it: 5x5 block + 3x3 Sobel + 3x3 peak.
_CORNER_REACH = CORNER_BLOCK // 2 + SOBEL_APERTURE // 2 + 1


def band_corners(gray: np.ndarray, face: Ellipse, threshold: float = 100.0,
                 stretched: bool = False) -> np.ndarray:
    """corner_points of the face's eye band, in frame pixels: (N, 2) float32 x, y.

    The filters run on the band's bounding box (plus the filters' reach, inside the face box)
    rather than the whole face box: the same corners, at about a third of the cost at 640x480.
    ``stretched``: on the band's own equalization (band_equalized), for an acquisition that
    found fewer than FEW_CORNERS. Only then: equalizing every band alone moved messi's first
    pair at 320x240 off its irises (0.9 -> 4.8 px) and lost messi_b's eyes at 320x240
    (measured on the 20 face x camera cases of test_vision_acquisition), and while tracking
    the corners also feed the optical flow.
    """
    x0, y0, x1, y1 = face.bbox(gray.shape[1], gray.shape[0])
    band = eye_band_mask(gray.shape, face)[y0:y1, x0:x1]
    bx, by, bw, bh = cv2.boundingRect(band)
    if bw == 0 or bh == 0:
        return np.zeros((0, 2), np.float32)
    r = _CORNER_REACH
    cx0, cy0 = max(bx - r, 0), max(by - r, 0)
    cx1, cy1 = min(bx + bw + r, band.shape[1]), min(by + bh + r, band.shape[0])
    roi = gray[y0 + cy0:y0 + cy1, x0 + cx0:x0 + cx1]
    if stretched:
        roi = band_equalized(roi, band[cy0:cy1, cx0:cx1])
    pts = corner_points(roi, band[cy0:cy1, cx0:cx1], threshold)
    return pts + np.array([x0 + cx0, y0 + cy0], np.float32)


def band_equalized(roi: np.ndarray, band: np.ndarray) -> np.ndarray:
    """``roi`` histogram-equalized over the eye band's own pixels (``band`` > 0).

    The paper equalizes the whole frame, and there a dark face in front of a bright or grey
    wall keeps only the lowest grey levels: astro_b's eye band at 640x480 on the grey wall
    spans levels 1-15 (p5-p95; the astronaut's 1-255), its band held 1 corner, K-means had no
    pair and the face was dropped. Equalized over the band alone it spans the whole range
    again (191 corners, both eyes within 1.8 px of the irises).
    """
    values = roi[band > 0]
    if values.size < 16:
        return roi
    hist = np.bincount(values, minlength=256).astype(np.float64)
    cdf = np.cumsum(hist)
    low = float(cdf[np.flatnonzero(hist)[0]])          # as equalizeHist: darkest level -> 0
    lut = np.clip(np.round(255.0 * (cdf - low) / max(cdf[-1] - low, 1.0)), 0, 255)
    return cv2.LUT(roi, lut.astype(np.uint8))


def eye_band_mask(shape: Tuple[int, int], face: Ellipse) -> np.ndarray:
    """The part of the face ellipse where eyes can be: upper half, below the top fifth."""
    mask = face.mask(shape, 0.95)
    half = 0.5 * face.l1
    top, bottom = int(face.cy - 0.62 * half), int(face.cy + 0.12 * half)
    mask[:max(top, 0)] = 0
    mask[max(bottom, 0):] = 0
    return mask


@dataclasses.dataclass(frozen=True)
class EyePair:
    """Image positions (px) of the user's right eye (image left) and left eye (image right)."""

    right: np.ndarray
    left: np.ndarray
    score: float = float('nan')     # lower of the two template correlations, if refined
    scores: Tuple[float, float] = (float('nan'), float('nan'))   # each eye's (right, left)

    @property
    def distance(self) -> float:
        return float(np.hypot(*(self.left - self.right)))


def cluster_eyes(points: np.ndarray, face: Ellipse, k: int = 6,
                 seed: int = 0) -> Tuple[List[EyePair], np.ndarray]:
    """K-means the corner points; return the cluster pairs that could be two eyes, best first.

    Non-eye clusters (hair, eyebrow ends, nostrils, glasses rims) are discarded by geometry: a pair
    must be nearly level, 25-65 % of the face width apart and straddle the face's vertical axis.
    The caller ranks the survivors by appearance (eye-template correlation). Returns
    (candidate pairs, cluster centres).
    """
    n = len(points)
    if n < 4:
        return [], np.zeros((0, 2), np.float32)
    k = min(k, n // 2)
    cv2.setRNGSeed(seed)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 0.5)
    _, labels, centres = cv2.kmeans(points, k, None, criteria, 2, cv2.KMEANS_PP_CENTERS)
    counts = np.bincount(labels.ravel(), minlength=k)
    scored = []
    for i in range(k):
        for j in range(k):
            score = pair_score(centres[i], centres[j], face)
            if score is not None and counts[i] >= 2 and counts[j] >= 2:
                scored.append((score, EyePair(centres[i].astype(float),
                                              centres[j].astype(float))))
    scored.sort(key=lambda sp: sp[0])
    return [pair for _, pair in scored], centres


def pair_score(right: np.ndarray, left: np.ndarray, face: Ellipse) -> Optional[float]:
    """How unlike two eyes of ``face`` the points are (0 best), None if they cannot be.

    A pair must be nearly level, 25-65 % of the face width apart, right eye on the image left;
    the score adds its midpoint's offset from the face axis, its tilt and its spacing's offset
    from 0.42 face widths (the 3D heads' pupils: 0.43-0.50, see plausible_pair).
    """
    width = max(face.l2, 1.0)
    dx, dy = float(left[0] - right[0]), float(left[1] - right[1])
    if dx <= 0 or not 0.25 <= dx / width <= 0.65 or abs(dy) > 0.25 * dx:
        return None
    mid = 0.5 * float(right[0] + left[0])
    return abs(mid - face.cx) / width + abs(dy) / dx + abs(dx / width - 0.42)


def plausible_pair(pair: EyePair, face: Ellipse, acquiring: bool = False) -> bool:
    """Eye pair vs face width: 0.29-0.8 of it when first found (0.15 while tracking), ~level.

    Measured: true pupils are 0.43-0.50 of the face ellipse's minor axis (3D heads, 0.31 on the
    flat photo card) apart; locks on the inner eye corners or nose bridge 0.20-0.28 (then every
    later estimate is scaled up by about 2, consistently enough to pass every other check).
    """
    dx, dy = pair.left - pair.right
    low = 0.29 if acquiring else 0.15
    tilt = 0.25 if acquiring else 0.35
    return low * face.l2 <= dx <= 0.8 * face.l2 + 4 and abs(dy) <= tilt * dx


def straddles_face_axis(right: np.ndarray, left: np.ndarray, face: Ellipse) -> bool:
    """Each eye on its own side of the face's vertical axis: what a neutral pair must show.

    A user looking straight ahead has the two eyes either side of the outline's centre (the
    3D heads' true irises: midpoint within 0.064 face widths of it, each eye 0.16-0.29 face
    widths out). messi_b's neutral at 640x480 was the right eye's outer glasses rim and the
    nose bridge, both left of the axis (37 px apart, irises 57): every angle then read about
    1.6 times too large and 22 frames were valid more than 10° off. The rule is kept loose
    (the axis itself, no margin): a camera mounted to one side sees the neutral face turned,
    its near eye close to the axis.
    """
    return bool(float(right[0]) < face.cx < float(left[0]))


def template_size(eye_distance_px: float) -> Tuple[int, int]:
    """Eye template (w, h): the paper's 50x36 px at a 63 px eye distance, scaled, made odd."""
    w = max(7, int(round(50.0 * eye_distance_px / 63.0)) | 1)
    h = max(5, int(round(36.0 * eye_distance_px / 63.0)) | 1)
    return w, h


def eye_foreshortening(beta: float, surface_angle: float) -> Tuple[float, float]:
    """Horizontal scale of the right and left eye's surroundings at yaw β against neutral (rad).

    The skin around an eye faces sideways by ``surface_angle`` on a curved head, so a turn to
    the user's left widens the right eye's patch by cos(θ - β) / cos θ and squeezes the left
    one's by cos(θ + β) / cos θ; θ = 0 is a flat face (both cos β). A neutral template matched
    unscaled on the squeezed far eye slides outward by pixels (3-5 px at 20° and 640x480,
    measured on the 3D heads), about a degree of yaw per pixel.
    """
    if not np.isfinite(beta):
        return 1.0, 1.0
    c = np.cos(surface_angle)
    scale = np.clip(np.cos(surface_angle - np.array([beta, -beta])) / c, 0.5, 1.6)
    return float(scale[0]), float(scale[1])


class FaceShapeEvidence:
    """Whether the user's face foreshortens as a flat face or a curved head, learned from turns.

    Both shapes are matched on every turned frame. One frame's correlation difference is noise:
    a quarter of messi's turned frames favour the flat shape, and choosing per frame made β_p
    jump (pooled 2.1° MAE, measured). The mean over the turned frames separates them: +0.03 to
    +0.22 on the 3D heads, -0.12 to -0.15 on flat photo cards (measured). Until ``min_frames``
    turned frames have been seen the face counts as flat (the paper's case).
    """

    MODES = ('auto', 'flat', 'curved')

    def __init__(self, mode: str = 'auto', min_frames: int = 3,
                 min_turn: float = float(np.radians(5.0))) -> None:
        if mode not in self.MODES:
            raise ValueError(f'eye_shape must be one of {self.MODES}, not {mode!r}')
        self.mode, self.min_frames, self.min_turn = mode, min_frames, min_turn
        self.decide_frames = 30
        self.total, self.frames = 0.0, 0

    def reset(self) -> None:
        """New templates (a new calibration): the evidence was about the old ones."""
        self.total, self.frames = 0.0, 0

    @property
    def curved(self) -> bool:
        if self.mode != 'auto':
            return self.mode == 'curved'
        return self.frames >= self.min_frames and self.total > 0.0

    def wants(self, beta: float) -> bool:
        """Match both shapes on this frame? Turned enough to tell them apart, not yet decided.

        Decided after ``decide_frames`` turned frames: from then on one shape is matched per frame
        (two cost a loaded 2-core machine about 0.5 ms more per turned frame at 640x480).
        """
        return self.mode == 'auto' and self.frames < self.decide_frames and self.turned(beta)

    def turned(self, beta: float) -> bool:
        """Turned enough (|β| ≥ ``min_turn``; NaN is not) for the two shapes to differ."""
        return bool(abs(beta) >= self.min_turn)

    def add(self, curved_minus_flat: float) -> None:
        """One turned frame's correlation of the curved shape minus the flat one's."""
        if np.isfinite(curved_minus_flat):
            self.total += float(curved_minus_flat)
            self.frames += 1


def foreshortened(template: np.ndarray, scale: float) -> np.ndarray:
    """``template`` resized horizontally by ``scale`` about its centre (odd width, height kept)."""
    if abs(scale - 1.0) < 0.02:
        return template
    width = max(5, int(round(template.shape[1] * scale)) | 1)
    return cv2.resize(template, (width, template.shape[0]), interpolation=cv2.INTER_AREA)


def cut_patch(gray: np.ndarray, centre: np.ndarray, size: Tuple[int, int]) -> Optional[np.ndarray]:
    """Sub-pixel patch of ``size`` (w, h) centred on ``centre``, or None if it leaves the image."""
    w, h = size
    x, y = float(centre[0]), float(centre[1])
    if x - w / 2 < 0 or y - h / 2 < 0 or x + w / 2 > gray.shape[1] or y + h / 2 > gray.shape[0]:
        return None
    return cv2.getRectSubPix(gray, (w, h), (x, y))


def _subpixel(score: np.ndarray, x: int, y: int) -> Tuple[float, float]:
    """Parabola fit through the correlation peak and its neighbours (±0.5 px)."""
    dx = dy = 0.0
    if 0 < x < score.shape[1] - 1:
        l_, c, r = score[y, x - 1], score[y, x], score[y, x + 1]
        den = l_ - 2 * c + r
        dx = 0.5 * (l_ - r) / den if den < 0 else 0.0
    if 0 < y < score.shape[0] - 1:
        u, c, d = score[y - 1, x], score[y, x], score[y + 1, x]
        den = u - 2 * c + d
        dy = 0.5 * (u - d) / den if den < 0 else 0.0
    return float(np.clip(dx, -0.5, 0.5)), float(np.clip(dy, -0.5, 0.5))


def match_template(gray: np.ndarray, template: np.ndarray, centre: np.ndarray,
                   radius: Tuple[int, int]) -> Tuple[Optional[np.ndarray], float]:
    """Normalized-correlation search for ``template`` within ±radius (px) of ``centre``.

    Returns (best sub-pixel centre or None, peak correlation in [-1, 1]).
    """
    th, tw = template.shape
    rx, ry = radius
    x0 = int(round(centre[0] - tw / 2.0)) - rx
    y0 = int(round(centre[1] - th / 2.0)) - ry
    xa, ya = max(x0, 0), max(y0, 0)
    xb = min(x0 + tw + 2 * rx, gray.shape[1])
    yb = min(y0 + th + 2 * ry, gray.shape[0])
    if xb - xa < tw + 2 or yb - ya < th + 2:
        return None, -1.0
    window = gray[ya:yb, xa:xb]
    score = cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)
    _, peak, _, (px, py) = cv2.minMaxLoc(score)
    if not np.isfinite(peak):
        return None, -1.0
    sx, sy = _subpixel(score, px, py)
    # getRectSubPix centres a w-wide patch at x: its left column sits at x - (w - 1) / 2.
    return np.array([xa + px + sx + (tw - 1) / 2.0, ya + py + sy + (th - 1) / 2.0]), float(peak)
