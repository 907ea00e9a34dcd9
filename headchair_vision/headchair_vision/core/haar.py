"""OpenCV's bundled Haar frontal-face cascade: the fallback localizer when skin colour fails.

Skin segmentation breaks on skin-coloured backgrounds (wood, beige walls); the cascade reads
luminance structure instead. It is slower, so it runs on a decimated image and only when the skin
region is implausible (or when selected explicitly).
"""
from __future__ import annotations

import os
from typing import Dict, Optional, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .eyes import pair_score
from .skin import Ellipse

_CASCADE = 'haarcascade_frontalface_default.xml'
# Both eye cascades: the plain one finds small, low-contrast eyes; the tree one eyes behind glasses.
_EYE_CASCADES = ('haarcascade_eye.xml', 'haarcascade_eye_tree_eyeglasses.xml')


_LOADED: Dict[str, cv2.CascadeClassifier] = {}


def _cascade(name: str) -> cv2.CascadeClassifier:
    """OpenCV's bundled cascade ``name``, parsed once per process (~50 ms for the three).

    vision_node's start-up warm-up runs a throw-away processor; without the cache the user's
    own processor parsed the XML again on the first frame with a face, under the start-up load
    of every node at once. Detection does not change a classifier, so sharing one is safe.
    """
    if name not in _LOADED:
        path = os.path.join(cv2.data.haarcascades, name)
        cascade = cv2.CascadeClassifier(path)
        if cascade.empty():
            raise VisionError(f'cannot load the Haar cascade {path}')
        _LOADED[name] = cascade
    return _LOADED[name]


class HaarFaceLocalizer:
    """Largest Haar face in a grey image, returned as an upright ellipse like the skin step's."""

    def __init__(self, max_width: int = 320, min_face_fraction: float = 0.12) -> None:
        self._cascade = _cascade(_CASCADE)
        self._eyes = [_cascade(name) for name in _EYE_CASCADES]
        self.max_width = max_width
        self.min_face_fraction = min_face_fraction

    def locate(self, gray: np.ndarray) -> Optional[Ellipse]:
        """Face ellipse (full-resolution px) or None. ``gray`` is HxW uint8."""
        scale = max(1, int(np.ceil(gray.shape[1] / float(self.max_width))))
        small = gray[::scale, ::scale] if scale > 1 else gray
        min_side = max(20, int(self.min_face_fraction * min(small.shape[:2])))
        faces = self._cascade.detectMultiScale(small, scaleFactor=1.1, minNeighbors=4,
                                               minSize=(min_side, min_side))
        if len(faces) == 0:
            return None
        x, y, w, h = (float(v) * scale for v in max(faces, key=lambda f: f[2] * f[3]))
        # The cascade box spans brows to mouth; the head ellipse is ~1.3x taller, centred lower.
        return Ellipse(x + w / 2.0, y + 0.55 * h, 1.3 * h, 0.9 * w, np.pi / 2.0,
                       np.pi * 1.3 * h * 0.9 * w / 4.0)

    def confirm(self, gray: np.ndarray, face: Ellipse) -> bool:
        """Is there a Haar face inside (a margin around) the skin ellipse? Cheap: ROI only."""
        x0, y0, x1, y1 = face.bbox(gray.shape[1], gray.shape[0], 1.3)
        roi = gray[y0:y1, x0:x1]
        if roi.shape[0] < 24 or roi.shape[1] < 24:
            return False
        side = max(20, int(0.35 * min(roi.shape[:2])))
        faces = self._cascade.detectMultiScale(roi, scaleFactor=1.1, minNeighbors=3,
                                               minSize=(side, side))
        return len(faces) > 0

    def eyes(self, gray: np.ndarray, face: Ellipse) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(right, left) eye centres from the eye cascades in the face's upper half, or None.

        Used only at acquisition before a calibration, as a check on the generic template's
        pair (brows, inner corners); the user's own templates then track them. ``gray`` is the
        luminance as shot: the frame-wide equalization flattens the eyes of a small or dark
        face (measured on the 3D heads: both eyes of 25 of 47 faces x cameras x poses within
        2 px as shot, 21 equalized). The pair is the detections' most face-like one
        (``pair_score``), not the two most level boxes: an eyebrow or a rim is also detected.
        """
        x0, y0, x1, y1 = face.bbox(gray.shape[1], gray.shape[0])
        y1 = int(min(y1, face.cy + 0.1 * face.l1))
        roi = gray[y0:y1, x0:x1]
        if roi.shape[0] < 12 or roi.shape[1] < 24:
            return None
        # The cascade's smallest window is 20 px: enlarge the ROI so an eye spans ~40 px.
        zoom = float(np.clip(40.0 / max(0.2 * face.l2, 1.0), 1.0, 4.0))
        big = (cv2.resize(roi, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_LINEAR)
               if zoom > 1 else roi)
        side = max(20, int(0.12 * face.l2 * zoom))
        found = [box for cascade in self._eyes
                 for box in cascade.detectMultiScale(big, scaleFactor=1.1, minNeighbors=3,
                                                     minSize=(side, side),
                                                     maxSize=(4 * side, 4 * side))]
        centres = [np.array([x0 + (x + w / 2.0) / zoom - 0.5 + 0.5 / zoom,
                             y0 + (y + h / 2.0) / zoom - 0.5 + 0.5 / zoom]) for x, y, w, h in found]
        scored = [(score, r, l_) for r in centres for l_ in centres
                  if (score := pair_score(r, l_, face)) is not None]
        if not scored:
            return None
        _, right, left = min(scored, key=lambda s: s[0])
        return right, left
