"""The user's neutral pose and eye templates (paper §2.1 step 2: "a known image of the face").

A calibration is captured from the user's own frontal frames: on request (vision_node's calibrate
service: the latest frames while the eyes stay put), or offline by the neutral protocol the user
is told, "look straight ahead when the recording starts" (:class:`FirstNeutral`: the first frame
with both eyes, averaged with the following ones while the eyes stay put). Until then a default
template cut from the rendered astronaut face is used to find the eyes, and no β_p is reported
(there is no neutral to measure from). A calibration also carries the head geometry β_p was
computed with (assumed, or measured by a calibration turn), so a saved or recorded one
reproduces the user's estimates.
"""
from __future__ import annotations

import collections
import dataclasses
import functools
import pathlib
from typing import Deque, List, Optional, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .eyes import cut_patch, template_size
from .geometry import HeadGeometry

Frame = Tuple[np.ndarray, np.ndarray, np.ndarray, float]     # gray, right eye, left eye, stamp


@dataclasses.dataclass(frozen=True)
class Calibration:
    """Neutral eye positions (px), the intrinsics they were seen with, the two eye templates.

    ``geometry``: the head geometry to estimate with (None: the configured one); ``stamps``: the
    neutral frames averaged (s), for the record.
    """

    right_eye: np.ndarray
    left_eye: np.ndarray
    camera_matrix: np.ndarray
    right_template: np.ndarray
    left_template: np.ndarray
    geometry: Optional[HeadGeometry] = None
    stamps: Tuple[float, ...] = ()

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

    def with_geometry(self, geometry: Optional[HeadGeometry]) -> 'Calibration':
        return dataclasses.replace(self, geometry=geometry)

    def describe(self) -> str:
        """One line for logs: where the neutral eyes are and from how many frames."""
        text = (f'neutral eyes ({self.right_eye[0]:.1f}, {self.right_eye[1]:.1f}) and '
                f'({self.left_eye[0]:.1f}, {self.left_eye[1]:.1f}) px')
        if self.stamps:
            text += (f' from {len(self.stamps)} frame(s) at {self.stamps[0]:.3f}-'
                     f'{self.stamps[-1]:.3f} s')
        return text

    def save(self, path: pathlib.Path) -> None:
        """Write as .npz (neutral pose, templates, geometry), e.g. to reuse across sessions."""
        extra = {}
        if self.geometry is not None:
            g = self.geometry
            extra = dict(eye_distance_mm=g.eye_distance_mm, pivot_behind_mm=g.pivot_behind_mm,
                         geometry_source=g.source, geometry_frames=g.frames,
                         turn_deg=np.array(g.turn_deg), geometry_residual_px=g.residual_px)
            if g.eye_points_per_face_width is not None:
                extra['eye_points_per_face_width'] = g.eye_points_per_face_width
        np.savez(path, right_eye=self.right_eye, left_eye=self.left_eye, k=self.camera_matrix,
                 right_template=self.right_template, left_template=self.left_template,
                 stamps=np.array(self.stamps, float), **extra)

    @classmethod
    def load(cls, path: pathlib.Path) -> 'Calibration':
        """Read a calibration written by :meth:`save`."""
        try:
            with np.load(path) as d:
                geometry = None
                if 'pivot_behind_mm' in d:
                    geometry = HeadGeometry(
                        float(d['eye_distance_mm']), float(d['pivot_behind_mm']),
                        str(d['geometry_source']), int(d['geometry_frames']),
                        tuple(float(v) for v in d['turn_deg']), float(d['geometry_residual_px']),
                        float(d['eye_points_per_face_width'])
                        if 'eye_points_per_face_width' in d else None)
                stamps = tuple(float(v) for v in d['stamps']) if 'stamps' in d else ()
                return cls(d['right_eye'], d['left_eye'], d['k'], d['right_template'],
                           d['left_template'], geometry, stamps)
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


def still_tolerance(eyes: np.ndarray, motion_px: float, motion_fraction: float) -> float:
    """How far (px) an eye may move and still count as 'put': max(px, fraction x eye distance).

    A fixed pixel bound would be too strict for a large face: nobody holds still to 0.6 px at
    100 px between the eyes.
    """
    eyes = np.atleast_2d(eyes)
    dist = float(np.median(np.hypot(eyes[:, 2] - eyes[:, 0], eyes[:, 3] - eyes[:, 1])))
    return max(motion_px, motion_fraction * dist)


def window_calibration(window: List[Frame], k: np.ndarray) -> Optional[Calibration]:
    """Mean eyes of the window; templates = mean of its patches (noise / sqrt(frames))."""
    if not window:
        return None
    eyes = np.array([np.concatenate([r, l_]) for _, r, l_, _ in window])
    mean = eyes.mean(axis=0)
    size = template_size(float(np.hypot(*(mean[2:] - mean[:2]))))
    patches = []
    for gray, r, l_, _ in window:
        pr, pl = cut_patch(gray, r, size), cut_patch(gray, l_, size)
        if pr is not None and pl is not None:
            patches.append((pr.astype(np.float32), pl.astype(np.float32)))
    if not patches:
        return None
    rt = np.clip(np.mean([p[0] for p in patches], axis=0) + 0.5, 0, 255).astype(np.uint8)
    lt = np.clip(np.mean([p[1] for p in patches], axis=0) + 0.5, 0, 255).astype(np.uint8)
    if rt.std() < 1.0 or lt.std() < 1.0:
        return None
    return Calibration(mean[:2], mean[2:], np.asarray(k, float), rt, lt,
                       stamps=tuple(float(f[3]) for f in window))


class _Collector:
    """Common settings: window length and the 'eyes stay put' tolerance."""

    def __init__(self, frames: int = 15, motion_px: float = 0.6,
                 motion_fraction: float = 0.02) -> None:
        if frames < 2 or motion_px <= 0 or motion_fraction < 0:
            raise ValueError('frames >= 2, motion_px > 0 and motion_fraction >= 0 required')
        self.frames = frames
        self.motion_px = motion_px
        self.motion_fraction = motion_fraction

    def _put(self, window: List[Frame], r: np.ndarray, l_: np.ndarray) -> bool:
        """Whether eyes (r, l_) are within the tolerance of the window's mean eyes."""
        eyes = np.array([np.concatenate([w[1], w[2]]) for w in window])
        tol = still_tolerance(eyes, self.motion_px, self.motion_fraction)
        return float(np.abs(np.concatenate([r, l_]) - eyes.mean(axis=0)).max()) <= tol

    def best_calibration(self, k: np.ndarray) -> Optional[Calibration]:
        """Fallback when no window qualified (only the steady heuristic has one)."""
        return None


class FirstNeutral(_Collector):
    """The neutral protocol: the first frame with both eyes measured, and the still ones after.

    The first frame is averaged with the following frames only while the eyes stay put (at most
    ``frames``). The user is told to look straight ahead when the recording starts; a head that
    starts moving right after the first frame gives a calibration of that first frame alone,
    never a later pose. Once the window has ended it is final: nothing later replaces it.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._window: List[Frame] = []
        self._closed = False

    def clear(self) -> None:
        """Eyes lost: a window in progress ends here (it keeps the frames it has)."""
        if self._window:
            self._closed = True

    def add(self, gray: np.ndarray, right: np.ndarray, left: np.ndarray, measured: bool,
            stamp: float = float('nan')) -> bool:
        """Add a frame; True once the window has ended (moved, lost, or full)."""
        if self._closed:
            return True
        r, l_ = np.asarray(right, float), np.asarray(left, float)
        if not measured or (self._window and not self._put(self._window, r, l_)):
            self._closed = bool(self._window)
            return self._closed
        self._window.append((gray, r, l_, stamp))
        self._closed = len(self._window) >= self.frames
        return self._closed

    def calibration(self, k: np.ndarray) -> Optional[Calibration]:
        return window_calibration(self._window, k) if self._closed else None

    def best_calibration(self, k: np.ndarray) -> Optional[Calibration]:
        """The window still open when the input ended (a recording that stops on the neutral)."""
        return window_calibration(self._window, k) if self._window else None


class RecentNeutral(_Collector):
    """The latest frames while the eyes stayed put: what a calibrate request averages.

    Walking back from the newest measured frame, frames join while their eyes are within the
    tolerance of the newest ones (at most ``frames``): a user who holds still for the request
    gets an averaged neutral, one who just arrived gets the current frame.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._recent: Deque[Frame] = collections.deque(maxlen=self.frames)

    def clear(self) -> None:
        self._recent.clear()

    def add(self, gray: np.ndarray, right: np.ndarray, left: np.ndarray, measured: bool,
            stamp: float = float('nan')) -> bool:
        if not measured:
            self._recent.clear()
            return False
        self._recent.append((gray, np.asarray(right, float), np.asarray(left, float), stamp))
        return True

    def calibration(self, k: np.ndarray) -> Optional[Calibration]:
        if not self._recent:
            return None
        window = [self._recent[-1]]
        for f in reversed(list(self._recent)[:-1]):
            if not self._put(window[:1], f[1], f[2]):
                break
            window.insert(0, f)
        return window_calibration(window, k)


class NeutralCollector(_Collector):
    """The 'auto' heuristic: the first ``frames`` consecutive steady frames with both eyes.

    Steady: every eye within the tolerance of the window's median. The stillest full window
    seen so far is kept as a fallback (``best_calibration``) for offline runs where no window is
    steady enough. This picks the stillest moments, which in a sweep are its extremes: use it
    only for inputs that do not follow the neutral protocol.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._window: Deque[Frame] = collections.deque(maxlen=self.frames)
        self._best: Optional[Tuple[float, List[Frame]]] = None

    def clear(self) -> None:
        self._window.clear()

    def add(self, gray: np.ndarray, right: np.ndarray, left: np.ndarray, measured: bool,
            stamp: float = float('nan')) -> bool:
        """Add a frame; True when the window is full and steady."""
        if not measured:
            self._window.clear()
            return False
        self._window.append((gray, np.asarray(right, float), np.asarray(left, float), stamp))
        if len(self._window) < self.frames:
            return False
        eyes = np.array([np.concatenate([w[1], w[2]]) for w in self._window])
        motion = float(np.abs(eyes - np.median(eyes, axis=0)).max())
        if self._best is None or motion < self._best[0]:
            self._best = (motion, list(self._window))
        return motion <= still_tolerance(eyes, self.motion_px, self.motion_fraction)

    def calibration(self, k: np.ndarray) -> Optional[Calibration]:
        """Calibration from the current (steady) window."""
        if len(self._window) < self.frames:
            return None
        return window_calibration(list(self._window), k)

    def best_calibration(self, k: np.ndarray) -> Optional[Calibration]:
        """Calibration from the stillest full window seen, steady or not (offline fallback)."""
        return None if self._best is None else window_calibration(self._best[1], k)


NEUTRAL_RULES = {'first': FirstNeutral, 'auto': NeutralCollector}
