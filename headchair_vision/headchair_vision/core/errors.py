"""Domain errors of the headchair_vision core."""
from __future__ import annotations


class VisionError(Exception):
    """Base error of the vision core (bad frames, bad parameters, unreadable sources)."""


class FrameError(VisionError):
    """A frame cannot be processed (wrong shape, dtype, encoding or size)."""


class SourceError(VisionError):
    """An image source (device, video file, folder, bag) cannot be opened or read."""
