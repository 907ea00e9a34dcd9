"""The live one-line status of a run: rate meter, progress bar and the line itself.

Kept apart from the node so that the text a user watches is unit-tested without ROS.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Deque, Optional

from tqdm import tqdm

__all__ = ['KEYS', 'KEY_LEGEND', 'RateMeter', 'Snapshot', 'STATE_NAMES', 'format_status',
           'key_action', 'progress_bar']

# headchair_msgs/ControlStatus STATE_* constants, as a user reads them.
STATE_NAMES = {0: 'UNCALIBRATED', 1: 'DISABLED', 2: 'WAIT_NEUTRAL', 3: 'ACTIVE',
               4: 'STOPPING', 5: 'ESTOP'}


# What a helper's key does: space and Esc both stop, because either is easy to hit in a hurry.
KEYS = {'c': 'calibrate', 'e': 'enable', 'd': 'disable', ' ': 'estop', '\x1b': 'estop',
        'x': 'release', 'q': 'quit'}
KEY_LEGEND = 'keys: c calibrate  e enable  d disable  space/Esc E-STOP  x release  q quit'


def key_action(key: str) -> Optional[str]:
    """The action of one typed key (letters in either case); None for any other key."""
    return KEYS.get(key if key in (' ', '\x1b') else key.lower())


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
    eyes: Optional[int] = None        # eyes vision measured in its last frame (0-2)
    vision_calibrated: Optional[bool] = None   # from vision's latched calibration topic
    u: Optional[float] = None         # m/s commanded to the chair
    w: Optional[float] = None         # rad/s
    state: Optional[int] = None
    reason: str = ''
    gesture: str = ''                 # the arm gesture's state ('arming…', 'armed'), if running
    note: str = ''                    # the answer to the last key pressed
    keys: bool = False                # whether keys are read (the line then names them)


def _deg(x: Optional[float], uncalibrated: bool = False) -> str:
    if x is None:
        return '   -- '
    if not math.isfinite(x):    # a helper told 'lost' would look for a face that is there
        return 'uncal ' if uncalibrated else ' lost '
    return f'{math.degrees(x):+5.1f}°'


def _num(x: Optional[float], fmt: str) -> str:
    return '  --' if x is None or not math.isfinite(x) else format(x, fmt)


def format_status(s: Snapshot, width: int = 120) -> str:
    """The status line, cut to ``width`` characters (no newline)."""
    state = STATE_NAMES.get(s.state, f'state {s.state}') if s.state is not None else 'no control'
    uncal = s.vision_calibrated is False
    eyes = '' if s.eyes is None else f'eyes {s.eyes}  '
    line = (f'{s.fps:4.1f} fps  {eyes}β {_deg(s.beta, uncal)}  α {_deg(s.alpha, uncal)}  '
            f'u {_num(s.u, "+.2f")} m/s  ω {_num(s.w, "+.2f")} rad/s  {state}')
    if s.reason and s.state != 3:
        line += f' ({s.reason})'
    if s.gesture:
        line += f' | gesture {s.gesture}'
    if s.note:
        line += f' | {s.note}'
    bar = progress_bar(s.frames, s.total_frames)
    if bar:
        line = f'{bar} {line}'
    if s.keys:   # first, so a narrow terminal cuts the detail rather than the keys
        line = f'[c cal e en d dis spc/Esc STOP x rel q quit] {line}'
    return line[:width]
