"""Face localization of the per-frame pipeline (paper §2.1 steps 1-4, and the Haar fallback).

:class:`FaceLocalization` is FrameProcessor's second base, as EyeMeasurement is: the state (the
previous face, the Haar localizer, the eye trackers, the Haar box's offset from the eyes) lives
in FrameProcessor; these methods only find the face. The paper's skin segmentation comes first;
where it finds no face-like region (a skin-coloured wall, a dark face on a grey one) the Haar
cascade does, and while both eyes are tracked its box is carried along with them.
"""
from __future__ import annotations

import dataclasses
from typing import Optional, Tuple

import cv2
import numpy as np

from .eye_measure import LOCALIZER_HAAR, LOCALIZER_NONE, LOCALIZER_SKIN
from .skin import Ellipse, plausible_face, skin_face


class FaceLocalization:
    """Face localization methods of FrameProcessor (its attributes are documented there)."""

    def _localize(self, bgr: np.ndarray, gray: np.ndarray) -> Tuple[Optional[Ellipse], int]:
        c = self.config
        h, w = gray.shape
        if c.localizer != 'haar':
            down = max(1, int(w // max(c.skin_width, 16)))
            face, region = skin_face(bgr, down)
            self._skin = (region, down)
            if plausible_face(face, w, h, self._previous_face):
                self._previous_face = face
                return face, LOCALIZER_SKIN
            if c.localizer == 'skin':
                return None, LOCALIZER_NONE
        tracked = self._face_from_eyes()
        if tracked is not None:
            return tracked, LOCALIZER_HAAR
        return self._haar_face(gray, bgr)

    def _tracking(self) -> bool:
        return all(t.initialized for t in self._trackers)

    def _haar_confirms(self, gray: np.ndarray, face: Ellipse) -> bool:
        return self._haar.confirm(gray, face)

    def _haar_face(self, gray: np.ndarray, bgr: np.ndarray) -> Tuple[Optional[Ellipse], int]:
        face = self._haar.locate(gray)
        if face is None:
            # Equalizing a frame filled by a skin-coloured wall flattens a small face's contrast
            # below the cascade's (measured on a dark-skinned face at 700 mm): try it as shot.
            face = self._haar.locate(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
        self._previous_face = face
        self._face_offset = None
        return (face, LOCALIZER_HAAR) if face is not None else (None, LOCALIZER_NONE)

    def _face_from_eyes(self) -> Optional[Ellipse]:
        """While both eyes are tracked, carry the last Haar ellipse along with them (no cascade)."""
        pr, pl = (t.predict_position() for t in self._trackers)
        if self._previous_face is None or self._face_offset is None or pr is None or pl is None:
            return None
        cx, cy = 0.5 * (pr + pl) + self._face_offset
        return dataclasses.replace(self._previous_face, cx=float(cx), cy=float(cy))
