"""Eye centres from a 68-point facial-landmark fit (dlib's shape predictor, iBUG 300-W layout).

Why a landmark fit: an eye template cut from the neutral frame is matched ever worse as a curved
head turns (the nose bridge, the eye socket and the far eye's corner change their look), so the
correlation peak slides along the eye by pixels, and one pixel is about one degree of yaw at
320x240. The six eyelid landmarks of each eye move with the eye itself; their mean stays on the
same place of the eye at every pose, for any face, without a template of that face.

Speed: only the shape predictor runs per frame (a cascade of regression trees, ~1 ms, independent
of the image size); dlib's HOG face detector (~100 ms at 320x240) never runs. The predictor is
started from a box: the previous frame's landmarks while tracking, else the skin ellipse or Haar
face, refined by a second fit from the first fit's own box.

Dependencies: the ``dlib-bin`` wheel (pinned in requirements.lock) and Debian's ``libdlib-data``
model file; scripts/setup.sh installs both. Missing either is a :class:`VisionError` that says
what to install.
"""
from __future__ import annotations

import dataclasses
import os
from typing import Optional, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .skin import Ellipse

DEFAULT_MODEL = '/usr/share/dlib/shape_predictor_68_face_landmarks.dat'
MODEL_ENV = 'HEADCHAIR_LANDMARK_MODEL'
FIT_SIDE = 160.0                 # px per box side the predictor sees
RIGHT_EYE = slice(36, 42)        # the user's right eye: image left (iBUG points 37-42)
LEFT_EYE = slice(42, 48)
# dlib's detector box relative to the bounding box of its 68 landmarks (measured on renders:
# the box is ~0.98 landmark-widths wide, centred 0.09 widths above the landmarks' centre).
_BOX_SIDE = 0.98
_BOX_RAISE = 0.09
# ... and relative to the skin ellipse (0.65 of its minor axis, centred 0.13 of it lower).
_ELLIPSE_SIDE = 0.65
_ELLIPSE_DROP = 0.13


@dataclasses.dataclass(frozen=True)
class FaceLandmarks:
    """68 landmark positions (px) and the eye centres derived from them."""

    points: np.ndarray            # (68, 2) float

    @property
    def right_eye(self) -> np.ndarray:
        return self.points[RIGHT_EYE].mean(axis=0)

    @property
    def left_eye(self) -> np.ndarray:
        return self.points[LEFT_EYE].mean(axis=0)

    @property
    def eye_openness(self) -> float:
        """Mean lid gap / eye width of both eyes (~0.3 open, < 0.12 shut): eye aspect ratio."""
        out = []
        for s in (RIGHT_EYE, LEFT_EYE):
            p = self.points[s]
            gap = 0.5 * (np.hypot(*(p[1] - p[5])) + np.hypot(*(p[2] - p[4])))
            out.append(gap / max(float(np.hypot(*(p[3] - p[0]))), 1e-6))
        return float(np.mean(out))

    def box(self) -> Tuple[float, float, float]:
        """Return the detector-style square these landmarks imply: centre x, centre y, side."""
        lo, hi = self.points.min(axis=0), self.points.max(axis=0)
        width = float(hi[0] - lo[0])
        return (float(lo[0] + hi[0]) / 2.0, float(lo[1] + hi[1]) / 2.0 - _BOX_RAISE * width,
                _BOX_SIDE * width)

    def ellipse(self) -> Ellipse:
        """An upright face ellipse around the landmarks (for the face box, the flow points)."""
        cx, cy, side = self.box()
        return Ellipse(cx, cy + 0.05 * side, 1.35 * side, 1.0 * side, np.pi / 2.0,
                       np.pi * 1.35 * side * side / 4.0)


def box_from_ellipse(face: Ellipse) -> Tuple[float, float, float]:
    """Starting box (centre x, centre y, side) for a face found as a skin or Haar ellipse."""
    return face.cx, face.cy + _ELLIPSE_DROP * face.l2, _ELLIPSE_SIDE * face.l2


def _load(model: str):
    try:
        import dlib
    except ImportError:
        raise VisionError(
            "eye_localizer 'landmarks' needs dlib: pip install the dlib-bin pinned in "
            'requirements.lock (scripts/setup.sh does), or set eye_localizer: template') from None
    if not os.path.isfile(model):
        raise VisionError(
            f'facial landmark model {model} not found: apt-get install libdlib-data '
            f'(scripts/setup.sh does), set {MODEL_ENV} / landmark_model to the 68-point '
            'shape_predictor .dat file, or set eye_localizer: template')
    try:
        return dlib, dlib.shape_predictor(model)
    except RuntimeError as exc:
        raise VisionError(f'cannot load the landmark model {model}: {exc}') from None


class LandmarkLocalizer:
    """Fits the 68-point model on a grey frame from a box; no face detection of its own."""

    def __init__(self, model: Optional[str] = None) -> None:
        path = model or os.environ.get(MODEL_ENV) or DEFAULT_MODEL
        self._dlib, self._predictor = _load(path)
        self.model = path

    def fit(self, gray: np.ndarray, box: Tuple[float, float, float]) -> Optional[FaceLandmarks]:
        """Landmarks of the face in ``box`` (centre x, centre y, side px); None if off-image."""
        cx, cy, side = box
        h, w = gray.shape[:2]
        if not (np.isfinite(cx) and np.isfinite(cy) and 8.0 <= side <= 2.0 * max(w, h)):
            return None
        if not (0 <= cx < w and 0 <= cy < h):
            return None
        # dlib returns whole pixels: fit on a crop resampled to FIT_SIDE px per box side, so the
        # rounding is a fraction of a frame pixel at every resolution.
        half, margin = side / 2.0, 0.6 * side
        x0, y0 = max(0, int(cx - half - margin)), max(0, int(cy - half - margin))
        x1, y1 = min(w, int(cx + half + margin) + 1), min(h, int(cy + half + margin) + 1)
        s = FIT_SIDE / side
        crop = cv2.resize(gray[y0:y1, x0:x1], None, fx=s, fy=s, interpolation=cv2.INTER_LINEAR)
        bx, by = (cx - x0 + 0.5) * s - 0.5, (cy - y0 + 0.5) * s - 0.5
        r = FIT_SIDE / 2.0
        rect = self._dlib.rectangle(int(round(bx - r)), int(round(by - r)),
                                    int(round(bx + r)), int(round(by + r)))
        shape = self._predictor(crop, rect)
        pts = np.array([(p.x, p.y) for p in shape.parts()], float)
        return FaceLandmarks((pts + 0.5) / s - 0.5 + np.array([x0, y0], float))

    def refine(self, gray: np.ndarray, box: Tuple[float, float, float],
               passes: int = 2) -> Optional[FaceLandmarks]:
        """Fit, then refit from the box the fit implies (a coarse start box converges)."""
        lm = None
        for _ in range(passes):
            lm = self.fit(gray, box)
            if lm is None:
                return None
            box = lm.box()
        return lm
