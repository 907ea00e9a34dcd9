"""A rendered head steered live through a small text file (camera_node source 'pose-file:PATH').

The file holds one line, ``yaw_deg pitch_deg [face_visible [eyes_closed]]``; it is read again
whenever it changes, so a test or an operator moves the rendered head while the graph runs (the
fault-injection suite turns it, covers the face or the eyes, brings it back to neutral). Write it
atomically (write a temporary file, then rename it over the old one).
"""
from __future__ import annotations

import os
from typing import Optional

import numpy as np

from .errors import SourceError
from .render import Pose, RenderConfig, camera_output, render_scene

NOISE_FRAMES = 16   # independent sensor-noise images, cycled (0.5 s at 30 fps)


def parse_pose(text: str) -> Pose:
    """``yaw pitch [face_visible [eyes_closed]]`` (degrees, 0/1) as a render Pose."""
    fields = text.split()
    if not 2 <= len(fields) <= 4:
        raise ValueError(f'expected "yaw pitch [face_visible [eyes_closed]]", got {text!r}')
    flags = [bool(int(f)) for f in fields[2:]] + [True, False][len(fields) - 2:]
    return Pose(yaw_deg=float(fields[0]), pitch_deg=float(fields[1]), face_visible=flags[0],
                eyes_closed=flags[1])


class PoseFileSource:
    """Renders the pose last read from ``path`` at the camera's pace (not live.

    Stamped on publication, never dropped).
    """

    live = False

    def __init__(self, path: str, fps: float = 30.0, config: Optional[RenderConfig] = None) -> None:
        self.path, self.fps = path, fps
        self.config = config or RenderConfig()
        self._mtime = -1
        self._i = 0
        self.pose = Pose()
        self._scene: Optional[tuple[Pose, np.ndarray]] = None
        self._noise: Optional[np.ndarray] = None
        self._reload()

    def _reload(self) -> None:
        try:
            mtime = os.stat(self.path).st_mtime_ns
            if mtime != self._mtime:
                with open(self.path) as f:
                    self.pose = parse_pose(f.read())
                self._mtime = mtime
        except (OSError, ValueError) as exc:
            raise SourceError(f'pose file {self.path}: {exc}') from None

    def read(self) -> Optional[np.ndarray]:
        """The next frame: a held pose reuses its scene, and the noise comes from a small bank.

        A fresh render with freshly drawn noise costs 12-15 ms at 320x240 (the noise alone
        6.5 ms), near half a core at 30 fps; this costs 0.4 ms held and 4 ms while turning. On
        a 2-core machine running the whole graph beside it, that share decides whether the nodes
        under test keep up: a starved vision node publishes late poses and the chair rightly
        stops, which is not the fault a test injects.
        """
        self._reload()
        self._i += 1
        if self._scene is None or self._scene[0] != self.pose:
            self._scene = (self.pose, render_scene(self.config, self.pose))
        scene = self._scene[1]
        noise = None
        if self.config.noise_sigma > 0:
            if self._noise is None or self._noise.shape[1:] != scene.shape:
                rng = np.random.default_rng(self.config.seed)
                self._noise = rng.normal(0.0, self.config.noise_sigma,
                                         (NOISE_FRAMES,) + scene.shape).astype(np.float32)
            noise = self._noise[self._i % NOISE_FRAMES]
        return camera_output(self.config, scene, self.pose.gain, self._i, noise)

    def close(self) -> None:
        pass
