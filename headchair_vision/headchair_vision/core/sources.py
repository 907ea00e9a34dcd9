"""Frame sources (V4L2 webcam, video file, image folder, rendered sequence) and intrinsics.

Every source is opened eagerly so that a missing device or unreadable file fails at start with a
:class:`SourceError` naming it. ``read()`` returns the next BGR frame, or None at the end of a
non-looping input; a live device that stops delivering raises SourceError from ``read()``.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
from typing import List, Optional, Protocol, Tuple

import cv2
import numpy as np
import yaml

from .errors import SourceError
from .render import LiveRenderer, RenderConfig
from .sequences import FramePose, sequence

IMAGE_SUFFIXES = ('.png', '.jpg', '.jpeg', '.bmp', '.tif', '.tiff', '.ppm', '.pgm')
DEFAULT_FOCAL_PER_WIDTH = 0.9375     # f = 0.9375 * width: 300 px at 320 (56 deg horizontal FOV)
DEFAULT_FPS = 30.0   # a render, an image folder, a webcam request, a file without a rate


@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics (px) for one image size; distortion is carried, not applied."""

    width: int
    height: int
    k: np.ndarray
    d: Tuple[float, ...] = ()
    distortion_model: str = 'plumb_bob'

    @classmethod
    def from_focal(cls, width: int, height: int, focal_px: float = 0.0,
                   cx: Optional[float] = None, cy: Optional[float] = None) -> 'Intrinsics':
        """Square pixels, principal point at the centre unless given; focal 0 -> the default."""
        f = focal_px if focal_px > 0 else DEFAULT_FOCAL_PER_WIDTH * width
        k = np.array([[f, 0.0, width / 2.0 if cx is None else cx],
                      [0.0, f, height / 2.0 if cy is None else cy], [0.0, 0.0, 1.0]])
        return cls(int(width), int(height), k)

    def scaled_to(self, width: int, height: int) -> 'Intrinsics':
        """The same camera at another resolution (calibration at 640x480, stream at 320x240)."""
        if (width, height) == (self.width, self.height):
            return self
        sx, sy = width / float(self.width), height / float(self.height)
        k = self.k.copy()
        k[0] *= sx
        k[1] *= sy
        return dataclasses.replace(self, width=int(width), height=int(height), k=k)


def load_camera_info_yaml(path: str) -> Intrinsics:
    """Read a ROS camera_info YAML (camera_calibration format: image_width, camera_matrix, ...)."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
        k = np.array(doc['camera_matrix']['data'], float).reshape(3, 3)
        d = tuple(float(v) for v in (doc.get('distortion_coefficients') or {}).get('data', []))
        return Intrinsics(int(doc['image_width']), int(doc['image_height']), k, d,
                          str(doc.get('distortion_model', 'plumb_bob')))
    except (OSError, yaml.YAMLError) as exc:
        raise SourceError(f'cannot read camera info {path}: {exc}') from None
    except (KeyError, TypeError, ValueError) as exc:
        raise SourceError(f'camera info {path} lacks a valid field: {exc!r}') from None


class FrameSource(Protocol):
    """What camera_node and headchair_estimate read frames from."""

    live: bool
    fps: float

    def read(self) -> Optional[np.ndarray]:
        ...

    def close(self) -> None:
        ...


class V4L2Source:
    """A webcam through OpenCV's V4L2 backend; read() blocks for the next frame."""

    live = True

    def __init__(self, device: str, width: int = 640, height: int = 480, fps: float = 30.0) -> None:
        if not os.path.exists(device):
            raise SourceError(f'camera device {device} does not exist')
        self._cap = cv2.VideoCapture(device, cv2.CAP_V4L2)
        if not self._cap.isOpened():
            raise SourceError(f'cannot open camera device {device} (busy, or not a V4L2 camera)')
        self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._cap.set(cv2.CAP_PROP_FPS, fps)
        self.fps = float(self._cap.get(cv2.CAP_PROP_FPS) or fps)
        self.device = device

    def read(self) -> Optional[np.ndarray]:
        ok, frame = self._cap.read()
        if not ok or frame is None:
            raise SourceError(f'camera {self.device} stopped delivering frames')
        return frame

    def close(self) -> None:
        self._cap.release()


class VideoFileSource:
    """A video file, optionally looped."""

    live = False

    def __init__(self, path: str, loop: bool = False, fps: float = 0.0) -> None:
        if not os.path.isfile(path):
            raise SourceError(f'video file {path} does not exist')
        self._cap = cv2.VideoCapture(path)
        ok, first = self._cap.read() if self._cap.isOpened() else (False, None)
        if not ok or first is None:
            raise SourceError(f'cannot decode video file {path}')
        self._first: Optional[np.ndarray] = first
        self.path, self.loop = path, loop
        rate = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if fps > 0 else (rate if 0.5 <= rate <= 240.0 else DEFAULT_FPS)

    def read(self) -> Optional[np.ndarray]:
        if self._first is not None:
            frame, self._first = self._first, None
            return frame
        ok, frame = self._cap.read()
        if ok:
            return frame
        if not self.loop:
            return None
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        ok, frame = self._cap.read()
        return frame if ok else None

    def close(self) -> None:
        self._cap.release()


def list_images(folder: str) -> List[pathlib.Path]:
    """Image files of ``folder`` in name order."""
    p = pathlib.Path(folder)
    return sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)


class FolderSource:
    """A folder of images in name order, optionally looped; unreadable images are skipped."""

    live = False

    def __init__(self, folder: str, loop: bool = False, fps: float = 30.0) -> None:
        if not os.path.isdir(folder):
            raise SourceError(f'image folder {folder} does not exist')
        self._files = list_images(folder)
        if not self._files:
            raise SourceError(f'image folder {folder} holds no {"/".join(IMAGE_SUFFIXES)} files')
        self.loop, self.fps, self._i = loop, fps, 0
        self.skipped: List[str] = []

    def read(self) -> Optional[np.ndarray]:
        while True:
            if self._i >= len(self._files):
                if not self.loop or len(self.skipped) >= len(self._files):
                    return None
                self._i = 0
            path = self._files[self._i]
            self._i += 1
            frame = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if frame is not None:
                return frame
            self.skipped.append(str(path))

    def close(self) -> None:
        self._files = []


class RenderedSource:
    """The built-in ground-truth sequence (core.sequences) rendered on the fly.

    Rendered as a live camera would deliver it (core.render.LiveRenderer: holds reuse their scene,
    the sensor noise comes from a seeded bank), so the demo's camera costs what a real one does.
    """

    live = False

    def __init__(self, name: str = 'driving', config: Optional[RenderConfig] = None,
                 loop: bool = False, fps: float = 30.0) -> None:
        self.poses: List[FramePose] = sequence(name, fps)
        self.config = config or RenderConfig()
        self.loop, self.fps, self._i = loop, fps, 0
        self.current: Optional[FramePose] = None
        self._renderer = LiveRenderer(self.config)

    def read(self) -> Optional[np.ndarray]:
        if self._i >= len(self.poses):
            if not self.loop:
                return None
            self._i = 0
        self.current = self.poses[self._i]
        self._i += 1
        return self._renderer.frame(self.current.pose, self.current.frame)

    def close(self) -> None:
        self.poses = []


def open_source(source: str, loop: bool = False, width: int = 640, height: int = 480,
                fps: float = 0.0, sequence_name: str = 'driving',
                render_config: Optional[RenderConfig] = None) -> FrameSource:
    """``source``: 'render', 'pose-file:PATH', a /dev/videoN device, an image folder or a video.

    ``fps`` <= 0 means the source's own rate: a video file's container rate, DEFAULT_FPS for
    the rest (a render, a pose file, a folder and a webcam request have no rate of their own).
    """
    rate = fps if fps > 0 else DEFAULT_FPS
    if source == 'render':
        return RenderedSource(sequence_name, render_config, loop, rate)
    if source.startswith('pose-file:'):
        from .pose_file import PoseFileSource
        return PoseFileSource(source.split(':', 1)[1], rate, render_config)
    if source.startswith('/dev/'):
        return V4L2Source(source, width, height, rate)
    if os.path.isdir(source):
        return FolderSource(source, loop, rate)
    return VideoFileSource(source, loop, fps)
