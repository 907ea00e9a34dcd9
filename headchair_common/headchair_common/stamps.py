"""Ages of message stamps against a node's clock: how every stage judges freshness.

A stage decides whether an input is fresh by the camera stamp (or heartbeat stamp) the input
carries, never by when it arrived: a backlog released by a process that was frozen arrives now
but was measured long ago, and must count as old. The helpers take plain integers (nanoseconds)
or builtin_interfaces/Time, so the pure cores stay free of rclpy.
"""
from __future__ import annotations

import math
from typing import Protocol

__all__ = ['stamp_ns', 'stamp_s', 'age_s', 'is_fresh']


class _Stamp(Protocol):
    sec: int
    nanosec: int


def stamp_ns(stamp: _Stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (0 for the unset stamp)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_s(stamp: _Stamp) -> float:
    """A builtin_interfaces/Time as float seconds (0.0 for the unset stamp)."""
    return stamp_ns(stamp) * 1e-9


def age_s(now_ns: int, stamp: _Stamp) -> float:
    """Seconds from ``stamp`` to ``now_ns``; +inf for an unset (zero) stamp.

    A stamp from the future gives a negative age; callers treat a stamp more than a little in the
    future as invalid too (``is_fresh``), since it would otherwise stay "fresh" for ever.
    """
    ns = stamp_ns(stamp)
    if ns <= 0:
        return math.inf
    return (now_ns - ns) * 1e-9


def is_fresh(now_ns: int, stamp: _Stamp, max_age_s: float, max_future_s: float = 0.05) -> bool:
    """True when ``stamp`` is at most ``max_age_s`` old and at most ``max_future_s`` ahead."""
    age = age_s(now_ns, stamp)
    return -max_future_s <= age <= max_age_s
