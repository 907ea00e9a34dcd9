"""Stamp ages: how every stage tells old data from new."""
import math

from builtin_interfaces.msg import Time

from headchair_common.stamps import age_s, is_fresh, seconds_to_stamp, stamp_ns, stamp_to_seconds


def test_age_and_freshness_by_the_stamp():
    now = 1_700_000_000_500_000_000
    st = Time(sec=1_700_000_000, nanosec=400_000_000)
    assert stamp_ns(st) == now - 100_000_000
    assert age_s(now, st) == 0.1
    assert is_fresh(now, st, 0.15) and not is_fresh(now, st, 0.05)
    assert age_s(now, Time()) == math.inf and not is_fresh(now, Time(), 10.0)  # unset: never
    future = Time(sec=1_700_000_000, nanosec=600_000_000)
    assert is_fresh(now, future, 0.15, max_future_s=0.2) and not is_fresh(now, future, 0.15)
    assert stamp_to_seconds(seconds_to_stamp(12.25)) == 12.25
