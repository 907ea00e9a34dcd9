"""The user's neutral pose and eye templates (paper §2.1 step 2: "a known image of the face").

A calibration is captured from the user's own frontal frame (vision_node's calibrate service, or
automatically from the first steady frames); until then a default template cut from the rendered
astronaut face is used to find the eyes, and no β_p is reported (there is no neutral to measure
from).
"""
from __future__ import annotations

import collections
import dataclasses
import functools
import pathlib
from typing import Deque, Optional, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .eyes import cut_patch, template_size


@dataclasses.dataclass(frozen=True)
class Calibration:
    """Neutral eye positions (px), the intrinsics they were seen with, and the two eye templates."""

    right_eye: np.ndarray
    left_eye: np.ndarray
    camera_matrix: np.ndarray
    right_template: np.ndarray
    left_template: np.ndarray

    @property
    def eye_distance_px(self) -> float:
        return float(np.hypot(*(self.left_eye - self.right_eye)))

    @classmethod
    def capture(cls, gray: np.ndarray, right: np.ndarray, left: np.ndarray,
                k: np.ndarray) -> Optional['Calibration']:
        """Cut 50x36-scaled templates at the eyes of ``gray``; None if they leave the image."""
        right, left = np.asarray(right, float), np.asarray(left, float)
        size = template_size(float(np.hypot(*(left - right))))
        rt, lt = cut_patch(gray, right, size), cut_patch(gray, left, size)
        if rt is None or lt is None or rt.std() < 1.0 or lt.std() < 1.0:
            return None
        return cls(right, left, np.asarray(k, float), rt, lt)

    def save(self, path: pathlib.Path) -> None:
        """Write as .npz (neutral pose + templates), e.g. to reuse across sessions."""
        np.savez(path, right_eye=self.right_eye, left_eye=self.left_eye, k=self.camera_matrix,
                 right_template=self.right_template, left_template=self.left_template)

    @classmethod
    def load(cls, path: pathlib.Path) -> 'Calibration':
        """Read a calibration written by :meth:`save`."""
        try:
            with np.load(path) as d:
                return cls(d['right_eye'], d['left_eye'], d['k'], d['right_template'],
                           d['left_template'])
        except (OSError, KeyError, ValueError) as exc:
            raise VisionError(f'cannot read calibration {path}: {exc}') from None


@functools.lru_cache(maxsize=1)
def default_templates() -> Tuple[Tuple[np.ndarray, np.ndarray], float]:
    """Generic eye templates from the rendered frontal astronaut face, and their eye distance (px).

    The right template is the mean of the right eye and the mirrored left eye (the left one its
    mirror), which makes the default less specific to one face: it only has to find somebody's
    eyes once, at acquisition; the user's own templates replace it at calibration.
    """
    from .render import Pose, RenderConfig, render_frame, true_eye_pixels
    from .skin import equalized_luminance

    cfg = RenderConfig(background='plain')
    gray = equalized_luminance(render_frame(cfg, Pose()))
    eyes = true_eye_pixels(cfg, Pose())
    cal = Calibration.capture(gray, eyes[0], eyes[1], cfg.camera_matrix)
    if cal is None:
        raise VisionError('default template does not fit the frontal render')
    mean = (cal.right_template.astype(np.float32) + cal.left_template[:, ::-1]) / 2.0
    right = np.clip(mean + 0.5, 0, 255).astype(np.uint8)
    return (right, np.ascontiguousarray(right[:, ::-1])), cal.eye_distance_px


def rescale(templates: Tuple[np.ndarray, np.ndarray],
            factor: float) -> Tuple[np.ndarray, np.ndarray]:
    """Resize both templates by ``factor`` (face nearer or farther than at capture)."""
    out = []
    for t in templates:
        w = max(7, int(round(t.shape[1] * factor)) | 1)
        h = max(5, int(round(t.shape[0] * factor)) | 1)
        out.append(cv2.resize(t, (w, h), interpolation=cv2.INTER_AREA))
    return out[0], out[1]


class NeutralCollector:
    """Finds the first ``frames`` consecutive steady frames with both eyes measured.

    Steady: every eye within max(``motion_px``, ``motion_fraction`` x eye distance) of the
    window's median (a fixed pixel bound would be too strict for a large face: nobody holds
    still to 0.6 px at 100 px between the eyes). The user is assumed to look straight at the
    camera then (the demo holds still 2 s; recorded sequences usually start frontal). The
    stillest full window seen so far is kept as a fallback (``best_calibration``) for offline
    runs where no window is steady enough. The templates average the window's eye patches.
    """

    def __init__(self, frames: int = 15, motion_px: float = 0.6,
                 motion_fraction: float = 0.02) -> None:
        if frames < 2 or motion_px <= 0 or motion_fraction < 0:
            raise ValueError('frames >= 2, motion_px > 0 and motion_fraction >= 0 required')
        self.frames = frames
        self.motion_px = motion_px
        self.motion_fraction = motion_fraction
        self._window: Deque[Tuple[np.ndarray, np.ndarray, np.ndarray]] = collections.deque(
            maxlen=frames)
        self._best: Optional[Tuple[float, list]] = None

    def clear(self) -> None:
        self._window.clear()

    def add(self, gray: np.ndarray, right: np.ndarray, left: np.ndarray, measured: bool) -> bool:
        """Add a frame; True when the window is full and steady."""
        if not measured:
            self._window.clear()
            return False
        self._window.append((gray, np.asarray(right, float), np.asarray(left, float)))
        if len(self._window) < self.frames:
            return False
        eyes = self._eyes(self._window)
        motion = float(np.abs(eyes - np.median(eyes, axis=0)).max())
        if self._best is None or motion < self._best[0]:
            self._best = (motion, list(self._window))
        dist = float(np.median(np.hypot(eyes[:, 2] - eyes[:, 0], eyes[:, 3] - eyes[:, 1])))
        return motion <= max(self.motion_px, self.motion_fraction * dist)

    @staticmethod
    def _eyes(window) -> np.ndarray:
        return np.array([np.concatenate([r, l_]) for _, r, l_ in window])

    def calibration(self, k: np.ndarray) -> Optional[Calibration]:
        """Calibration from the current (steady) window: median eyes, templates averaged over it."""
        if len(self._window) < self.frames:
            return None
        return self._from_window(list(self._window), k)

    def best_calibration(self, k: np.ndarray) -> Optional[Calibration]:
        """Calibration from the stillest full window seen, steady or not (offline fallback)."""
        return None if self._best is None else self._from_window(self._best[1], k)

    def _from_window(self, window, k: np.ndarray) -> Optional[Calibration]:
        """Median eyes; templates = mean of the window's patches (noise / sqrt(frames))."""
        eyes = self._eyes(window)
        med = np.median(eyes, axis=0)
        size = template_size(float(np.hypot(*(med[2:] - med[:2]))))
        patches = []
        for gray, r, l_ in window:
            pr, pl = cut_patch(gray, r, size), cut_patch(gray, l_, size)
            if pr is not None and pl is not None:
                patches.append((pr.astype(np.float32), pl.astype(np.float32)))
        if not patches:
            return None
        rt = np.clip(np.mean([p[0] for p in patches], axis=0) + 0.5, 0, 255).astype(np.uint8)
        lt = np.clip(np.mean([p[1] for p in patches], axis=0) + 0.5, 0, 255).astype(np.uint8)
        if rt.std() < 1.0 or lt.std() < 1.0:
            return None
        return Calibration(med[:2], med[2:], np.asarray(k, float), rt, lt)
