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
from .render import LiveRenderer, Pose, RenderConfig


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
        self._renderer = LiveRenderer(self.config)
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
        """The next frame of the pose the file holds now (core.render.LiveRenderer: why cheap)."""
        self._reload()
        self._i += 1
        return self._renderer.frame(self.pose, self._i)

    def close(self) -> None:
        pass
