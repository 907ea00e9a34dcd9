"""The live one-line status of a run: rate meter, progress bar and the line itself.

Kept apart from the node so that the text a user watches is unit-tested without ROS.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Deque, Optional

from tqdm import tqdm

__all__ = ['RateMeter', 'Snapshot', 'STATE_NAMES', 'format_status', 'progress_bar']

# headchair_msgs/ControlStatus STATE_* constants, as a user reads them.
STATE_NAMES = {0: 'UNCALIBRATED', 1: 'DISABLED', 2: 'WAIT_NEUTRAL', 3: 'ACTIVE',
               4: 'STOPPING', 5: 'ESTOP'}


class RateMeter:
    """Events per second over a sliding window (s), from event times on any clock."""

    def __init__(self, window_s: float = 1.0) -> None:
        if not window_s > 0:
            raise ValueError(f'window must be > 0 s, got {window_s}')
        self._window = window_s
        self._times: Deque[float] = collections.deque()

    def add(self, t: float) -> None:
        """Count one event at time ``t`` (s)."""
        self._times.append(t)

    def rate(self, now: float) -> float:
        """Events per second in the window ending at ``now``."""
        while self._times and self._times[0] < now - self._window:
            self._times.popleft()
        return len(self._times) / self._window


def progress_bar(done: int, total: int, width: int = 20) -> str:
    """'[#####-----]  50%' for ``done`` of ``total``; empty text when the total is unknown.

    tqdm draws it (format only: the status line owns the terminal line and the carriage return).
    """
    if total <= 0:
        return ''
    return tqdm.format_meter(min(max(done, 0), total), total, 0.0, ncols=width + 7,
                             bar_format='[{bar}] {percentage:3.0f}%', ascii='-#')


@dataclass
class Snapshot:
    """What the status line shows; None where nothing has been received yet."""

    fps: float = 0.0
    frames: int = 0
    total_frames: int = 0
    beta: Optional[float] = None      # rad, fused; NaN when invalid
    alpha: Optional[float] = None     # rad
    u: Optional[float] = None         # m/s commanded to the chair
    w: Optional[float] = None         # rad/s
    state: Optional[int] = None
    reason: str = ''


def _deg(x: Optional[float]) -> str:
    if x is None:
        return '   -- '
    return ' lost ' if not math.isfinite(x) else f'{math.degrees(x):+5.1f}°'


def _num(x: Optional[float], fmt: str) -> str:
    return '  --' if x is None or not math.isfinite(x) else format(x, fmt)


def format_status(s: Snapshot, width: int = 120) -> str:
    """The status line, cut to ``width`` characters (no newline)."""
    state = STATE_NAMES.get(s.state, f'state {s.state}') if s.state is not None else 'no control'
    line = (f'{s.fps:4.1f} fps  β {_deg(s.beta)}  α {_deg(s.alpha)}  '
            f'u {_num(s.u, "+.2f")} m/s  ω {_num(s.w, "+.2f")} rad/s  {state}')
    if s.reason and s.state != 3:
        line += f' ({s.reason})'
    bar = progress_bar(s.frames, s.total_frames)
    if bar:
        line = f'{bar} {line}'
    return line[:width]
