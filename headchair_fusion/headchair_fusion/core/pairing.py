"""Stamp-ordered pairing of the per-frame samples of several sources (a small reorder buffer).

The homography and flow estimates of one camera frame carry that frame's stamp but arrive as
separate messages, in either order. Samples wait here until every *live* source (one heard from
within ``source_timeout_s`` of stamp time) has delivered for that stamp, or until a newer stamp
is ``window_s`` ahead; frames then leave strictly in stamp order. A sample older than the last
released frame, or repeating a source's stamp, is out of order and rejected (counted); it still
proves its source alive. Otherwise a source quiet for ``source_timeout_s`` (both, after vision_node
stalled) whose samples then arrive just after the other's would stay dead for good: each frame is
released on the other source alone, so every one of its samples comes too late, and the fused head
lags a pair window behind the camera (a fault-injection run here: after a vision_node freeze,
fusion_node rejected every flow pose as out of order, the gate faded for late poses and the chair
would not turn for the next minute). The price: a source that keeps arriving later than
``window_s`` delays every frame by ``window_s`` instead of being dropped after
``source_timeout_s``.
"""
from __future__ import annotations

import math
from typing import Generic, Optional, TypeVar

from headchair_fusion.core.errors import ConfigError

__all__ = ['StampPairer']

T = TypeVar('T')


class StampPairer(Generic[T]):
    """Collects samples by stamp and releases complete frames in stamp order."""

    def __init__(self, sources: tuple[str, ...], window_s: float = 0.1,
                 source_timeout_s: float = 0.5) -> None:
        if window_s <= 0 or source_timeout_s <= 0:
            raise ConfigError(f'window_s and source_timeout_s must be > 0, got {window_s}, '
                              f'{source_timeout_s}')
        self.sources = sources
        self.window_s = window_s
        self.source_timeout_s = source_timeout_s
        self._pending: dict[float, dict[str, T]] = {}
        self._last_seen: dict[str, float] = {}
        self._released = -math.inf
        self.out_of_order = 0

    def add(self, source: str, stamp_s: float, sample: T) -> list[tuple[float, dict[str, T]]]:
        """Add one sample; return the frames (stamp, {source: sample}) now ready, oldest first."""
        if source not in self.sources:
            raise ConfigError(f'unknown source {source!r}; expected one of {self.sources}')
        if stamp_s <= self._released or source in self._pending.get(stamp_s, {}) or (
                stamp_s < self._last_seen.get(source, -math.inf)):
            self.out_of_order += 1
            if self._last_seen and stamp_s > self._last_seen.get(source, -math.inf):
                self._last_seen[source] = stamp_s   # late, not dead: wait for it next frame
            return []
        if not self._last_seen:
            # Until a source has been quiet for source_timeout_s, every configured one is expected.
            self._last_seen = {s: stamp_s for s in self.sources}
        self._last_seen[source] = stamp_s
        self._pending.setdefault(stamp_s, {})[source] = sample
        return self._release(max(self._last_seen.values()))

    def flush(self, now_s: Optional[float] = None) -> list[tuple[float, dict[str, T]]]:
        """Release frames older than ``now_s - window_s`` (all frames when ``now_s`` is None)."""
        return self._release(math.inf if now_s is None else now_s)

    def _live(self, newest: float) -> set[str]:
        return {s for s, t in self._last_seen.items() if newest - t <= self.source_timeout_s}

    def _release(self, newest: float) -> list[tuple[float, dict[str, T]]]:
        live = self._live(max(self._last_seen.values(), default=newest))
        ready_upto = -math.inf
        for stamp in sorted(self._pending):
            if live <= set(self._pending[stamp]) or newest - stamp > self.window_s:
                ready_upto = stamp  # complete or timed out: it and everything older may go
        out = []
        for stamp in sorted(s for s in self._pending if s <= ready_upto):
            out.append((stamp, self._pending.pop(stamp)))
            self._released = stamp
        return out
