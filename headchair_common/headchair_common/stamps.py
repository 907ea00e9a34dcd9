"""Header stamps: to and from float seconds (the cores work in seconds), and their ages.

A stage decides whether an input is fresh by the camera stamp (or heartbeat stamp) the input
carries, never by when it arrived: a backlog released by a process that was frozen arrives now
but was measured long ago, and must count as old.
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time

__all__ = ['age_s', 'is_fresh', 'seconds_to_stamp', 'stamp_ns', 'stamp_to_seconds']


def stamp_to_seconds(stamp: Time) -> float:
    """Return a header stamp as seconds (float)."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(t: float) -> Time:
    """Return seconds as a header stamp, rounded to the nanosecond."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(stamp: Time) -> int:
    """A header stamp as integer nanoseconds (0 for the unset stamp)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def age_s(now_ns: int, stamp: Time) -> float:
    """Seconds from ``stamp`` to ``now_ns``; +inf for an unset (zero) stamp.

    A stamp from the future gives a negative age; ``is_fresh`` refuses one more than a little
    ahead, since it would otherwise stay "fresh" for ever.
    """
    ns = stamp_ns(stamp)
    return math.inf if ns <= 0 else (now_ns - ns) * 1e-9


def is_fresh(now_ns: int, stamp: Time, max_age_s: float, max_future_s: float = 0.05) -> bool:
    """True when ``stamp`` is at most ``max_age_s`` old and at most ``max_future_s`` ahead."""
    return -max_future_s <= age_s(now_ns, stamp) <= max_age_s
