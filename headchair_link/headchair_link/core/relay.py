"""The two ends of the link without ROS: Signer (what leaves), Verifier (what arrives), LinkWatch.

The Verifier accepts a frame only if it is signed, its MAC verifies with this installation's
key, it is fresh and new (ReplayGuard) and its channel is one this end receives; every other
frame is dropped and counted under its reason, for /diagnostics.
"""
from __future__ import annotations

import dataclasses
import secrets
from typing import Dict, Iterable, Optional, Tuple

from .frame import BadSignature, Frame, FrameError, key_id, sign, verify
from .replay import ReplayConfig, ReplayGuard

DROP_REASONS = ('unsigned', 'forged', 'replayed', 'stale', 'unknown_channel')


class Signer:
    """Signs outgoing payloads with a fresh random session and a sequence over all channels."""

    def __init__(self, key: bytes, session: Optional[int] = None) -> None:
        self._key = key
        self.session = secrets.randbits(64) if session is None else session
        self.sequence = 0

    def sign(self, channel: str, payload: bytes, now_ns: int) -> bytes:
        """The frame for ``payload`` on ``channel``, stamped with the sender clock ``now_ns``."""
        self.sequence += 1
        return sign(self._key, Frame(self.session, self.sequence, now_ns, channel, payload))


@dataclasses.dataclass
class Verdict:
    """The outcome for one received frame: ``frame`` if accepted, else the drop reason."""

    frame: Optional[Frame]
    reason: str = ''
    detail: str = ''


class Verifier:
    """Authenticates received frames and keeps the drop counts."""

    def __init__(self, key: bytes, accept: Iterable[str],
                 replay: ReplayConfig = ReplayConfig()) -> None:
        self._key = key
        self.key_id = key_id(key).hex()
        self._accept = frozenset(accept)
        self._guard = ReplayGuard(replay)
        self.accepted = 0
        self.dropped: Dict[str, int] = {r: 0 for r in DROP_REASONS}

    def check(self, data: bytes, now_ns: int) -> Verdict:
        """Verdict on the raw bytes of one received frame (``now_ns``: this end's wall clock)."""
        try:
            frame = verify(self._key, data)
        except BadSignature as exc:
            return self._drop('forged', str(exc))
        except FrameError as exc:
            return self._drop('unsigned', str(exc))
        reason, detail = self._guard.check(frame, now_ns)
        if reason:
            return self._drop(reason, f'{frame.channel}: {detail}')
        if frame.channel not in self._accept:
            return self._drop('unknown_channel', f"'{frame.channel}' is not received here")
        self.accepted += 1
        return Verdict(frame)

    def _drop(self, reason: str, detail: str) -> Verdict:
        self.dropped[reason] += 1
        return Verdict(None, reason, detail)


class LinkWatch:
    """Healthy while an authenticated frame arrived within ``timeout_s``; reports transitions."""

    def __init__(self, timeout_s: float) -> None:
        if not 0.01 <= timeout_s <= 5.0:
            raise ValueError(f'link timeout must be in [0.01, 5] s, got {timeout_s}')
        self.timeout_s = timeout_s
        self.last_good: Optional[float] = None
        self.healthy = False
        self.losses = 0

    def good(self, now: float) -> bool:
        """An authenticated frame arrived at ``now`` (monotonic s); True if the link came up."""
        self.last_good = now
        came_up = not self.healthy
        self.healthy = True
        return came_up

    def poll(self, now: float) -> bool:
        """True once, when the link is declared lost (no good frame for ``timeout_s``)."""
        if self.healthy and self.last_good is not None and now - self.last_good > self.timeout_s:
            self.healthy = False
            self.losses += 1
            return True
        return False

    def age(self, now: float) -> Tuple[bool, float]:
        """(healthy, seconds since the last good frame; inf if none yet)."""
        return self.healthy, (now - self.last_good) if self.last_good is not None else float('inf')
