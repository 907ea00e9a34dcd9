"""Face localization of the per-frame pipeline (paper §2.1 steps 1-4, and the Haar fallback).

:class:`FaceLocalization` is FrameProcessor's second base, as EyeMeasurement is: the state (the
previous face, the Haar localizer, the eye trackers, the Haar box's offset from the eyes) lives
in FrameProcessor; these methods find the face, and judge a new neutral eye pair against the
face's width (``_sized``). The paper's skin segmentation comes first; where it finds no
face-like region (a skin-coloured wall, a dark face on a grey one) the Haar cascade does, and
while both eyes are tracked its box is carried along with them.
"""
from __future__ import annotations

import dataclasses
from typing import Optional, Tuple

import cv2
import numpy as np

from .calibration import Calibration
from .eye_measure import LOCALIZER_HAAR, LOCALIZER_NONE, LOCALIZER_SKIN
from .geometry import face_width_geometry
from .skin import Ellipse, plausible_face, skin_face

ROUND_REGION = 1.6      # skin regions less elongated than this are checked for a Haar face
NARROWER_FACE = 0.6     # ... which is taken when narrower than this fraction of the region


def _same_region(a: Ellipse, b: Ellipse) -> bool:
    """Two skin ellipses of one still region: centres within a tenth of the width, sizes 10 %."""
    return bool(np.hypot(a.cx - b.cx, a.cy - b.cy) <= 0.1 * a.l2
                and abs(a.l1 - b.l1) <= 0.1 * a.l1 and abs(a.l2 - b.l2) <= 0.1 * a.l2)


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
                inner = None if self._tracking() else self._face_inside(gray, face)
                self._previous_face = inner if inner is not None else face
                return (inner, LOCALIZER_HAAR) if inner is not None else (face, LOCALIZER_SKIN)
            if c.localizer == 'skin':
                return None, LOCALIZER_NONE
        tracked = self._face_from_eyes()
        if tracked is not None:
            return tracked, LOCALIZER_HAAR
        return self._haar_face(gray, bgr)

    def _face_inside(self, gray: np.ndarray, skin: Ellipse) -> Optional[Ellipse]:
        """Acquiring on a skin region as round as a head without its neck: the Haar face in it.

        A head over its neck gives a region 1.9-3.1 times as tall as wide (every face and
        camera of the set). A skin-coloured object touching the head (a disc behind the hair)
        makes it rounder and much wider than the face. The eye band and the pair-width bounds
        then come from the wrong ellipse: the astronaut's true eyes were too close together for
        it, and a pair on the hair was taken, tracked and reported valid up to 15° off. A Haar
        face well inside such a region is the face; the region is the face when there is none.
        Measured Haar / region widths: 0.53 there; 0.67-0.75 on a flat face photo, whose region
        is round (no neck) and is the face; 0.83-1.15 on the 3D heads over their necks.
        """
        if skin.l1 >= ROUND_REGION * skin.l2:
            return None
        last = self._inside_check
        if last is not None and _same_region(last[0], skin):
            # The cascade costs ~55 ms at 320x240: once per region, not on every frame of an
            # acquisition (a flat face photo is round and is checked; its answer is None).
            found = last[1]
            return None if found is None else dataclasses.replace(
                found, cx=found.cx + skin.cx - last[0].cx, cy=found.cy + skin.cy - last[0].cy)
        found = self._haar.locate(gray)
        x0, y0, x1, y1 = skin.bbox(gray.shape[1], gray.shape[0])
        if found is not None and (found.l2 > NARROWER_FACE * skin.l2
                                  or not (x0 <= found.cx <= x1 and y0 <= found.cy <= y1)):
            found = None
        self._inside_check = (skin, found)
        return found

    def _tracking(self) -> bool:
        return all(t.initialized for t in self._trackers)

    def _haar_confirms(self, gray: np.ndarray, face: Ellipse) -> bool:
        return self._haar.confirm(gray, face)

    def _haar_located(self, gray: np.ndarray, bgr: np.ndarray) -> Optional[Ellipse]:
        """The Haar face on the equalized frame, else on the frame as shot.

        Equalizing can flatten a face's contrast below the cascade's: on a frame filled by a
        skin-coloured wall (a dark-skinned face at 700 mm), and on the neutral frames of 21 of
        the 40 face x camera pairs of the sets (astro_b on all 8 cameras, messi_b on 7). As
        shot, the cascade found every one.
        """
        face = self._haar.locate(gray)
        return face if face is not None else self._haar.locate(
            cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))

    def _haar_face(self, gray: np.ndarray, bgr: np.ndarray) -> Tuple[Optional[Ellipse], int]:
        face = self._haar_located(gray, bgr)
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

    def _sized(self, cal: Calibration, gray: np.ndarray) -> Calibration:
        """``cal`` with the face-width lever when its pair is narrower than any pupil pair.

        Two widths must both say so: the skin outline's over the neutral frames, and the Haar
        face's on this one (one or two cascade calls per calibration: ``_haar_located``). A skin
        region wider than the face (a flat photo card, hair or a neck merged in) alone would
        shorten every angle.
        """
        widths = [w for t, w in self._face_widths if t in cal.stamps] or \
            [w for _, w in list(self._face_widths)[-1:]]
        haar = self._haar_located(gray, self._bgr) if widths else None
        if haar is None:
            return cal
        g = face_width_geometry(cal.eye_distance_px, min(float(np.median(widths)), haar.l2),
                                self.config.eye_distance_mm, self.config.pivot_behind_mm)
        return cal if g is None else cal.with_geometry(g)
