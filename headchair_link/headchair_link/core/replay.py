"""Replay protection: a stamp window plus strictly increasing sequence numbers per sender session.

A captured frame replayed later is older than the window; replayed at once, its sequence number
was already seen. Each sender start draws a random 64-bit session, so a restarted sender is
accepted without the receiver keeping state on disk, and a replay of a previous session's frames
still fails (the window, and the per-session record of the last sequence while it is remembered).
The window needs the two computers' clocks synchronized (NTP/chrony) well inside it.
"""
from __future__ import annotations

import collections
import dataclasses
from typing import Dict, Tuple

from .frame import Frame


@dataclasses.dataclass(frozen=True)
class ReplayConfig:
    """``window_s``: largest |receiver clock - sender stamp|; ``sessions``: senders remembered."""

    window_s: float = 0.5
    sessions: int = 16

    def __post_init__(self) -> None:
        if not 0.0 < self.window_s <= 10.0:
            raise ValueError(f'stamp window must be in (0, 10] s, got {self.window_s}')
        if self.sessions < 1:
            raise ValueError('must remember at least one session')


class ReplayGuard:
    """Decides whether an authenticated frame is new: ``check`` returns '' or the reason."""

    def __init__(self, config: ReplayConfig = ReplayConfig()) -> None:
        self.config = config
        self._last: 'collections.OrderedDict[int, Dict[str, int]]' = collections.OrderedDict()

    def check(self, frame: Frame, now_ns: int) -> Tuple[str, str]:
        """('', '') if fresh (and record it), else (counter name, reason)."""
        age = (now_ns - frame.stamp_ns) * 1e-9
        if abs(age) > self.config.window_s:
            return 'stale', f'stamp {age:+.3f} s from our clock (window {self.config.window_s} s)'
        seqs = self._last.get(frame.session)
        last = None if seqs is None else seqs.get(frame.channel)
        if last is not None and frame.sequence <= last:
            return 'replayed', f'sequence {frame.sequence} already seen (last {last})'
        if seqs is None:
            seqs = self._last[frame.session] = {}
            while len(self._last) > self.config.sessions:
                self._last.popitem(last=False)
        self._last.move_to_end(frame.session)
        seqs[frame.channel] = frame.sequence
        return '', ''
