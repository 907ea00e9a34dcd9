"""Header stamps to and from float seconds (the core modules work in seconds)."""
from __future__ import annotations

from builtin_interfaces.msg import Time

__all__ = ['seconds_to_stamp', 'stamp_to_seconds']


def stamp_to_seconds(stamp: Time) -> float:
    """Return a header stamp as seconds (float)."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(t: float) -> Time:
    """Return seconds as a header stamp, rounded to the nanosecond."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
