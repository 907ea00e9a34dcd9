"""Dead reckoning from measured velocities."""
import math

import pytest

from headchair_driver.core import Odometry


def test_straight_line_and_full_circle():
    """1 m/s for 1 s goes 1 m; a full turn at constant u, omega closes the circle."""
    o = Odometry()
    for _ in range(50):
        o.update(1.0, 0.0, 0.02)
    assert (o.x, o.y, o.yaw) == pytest.approx((1.0, 0.0, 0.0), abs=1e-9)
    o = Odometry()
    steps = 500
    for _ in range(steps):
        o.update(0.5, 2 * math.pi / 10.0, 10.0 / steps)
    assert (o.x, o.y) == pytest.approx((0.0, 0.0), abs=1e-9)
    o = Odometry()
    for _ in range(125):  # quarter turn, radius 0.5 / (pi/5) m
        o.update(0.5, 2 * math.pi / 10.0, 0.02)
    r = 0.5 / (2 * math.pi / 10.0)
    assert (o.x, o.y, o.yaw) == pytest.approx((r, r, math.pi / 2), abs=1e-9)


def test_gaps_longer_than_max_dt_are_not_bridged():
    """After a link outage the pose is not extrapolated across the gap."""
    o = Odometry()
    o.update(1.0, 0.0, 5.0)
    o.update(1.0, 0.0, -0.1)
    assert (o.x, o.y) == (0.0, 0.0)
