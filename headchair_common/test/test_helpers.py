"""The shared ROS helpers: descriptors that rclpy enforces, one QoS per contract topic, stamps."""
from __future__ import annotations

import pytest
from builtin_interfaces.msg import Time
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from headchair_common.params import descriptor
from headchair_common.qos import command_qos, image_qos, latched_qos, newest_image_qos
from headchair_common.stamps import seconds_to_stamp, stamp_to_seconds


def test_descriptor_range_is_enforced_by_rclpy_with_endpoints_inclusive(ros_context) -> None:
    """A gain outside its descriptor's range is refused at declaration; the endpoints pass."""
    node = Node('descriptor_probe', context=ros_context)
    try:
        d = descriptor('gain (1/s)', 0.5, 2.0)
        assert d.read_only and d.description == 'gain (1/s)'
        assert node.declare_parameter('k_end', 2.0, d).value == 2.0
        with pytest.raises(InvalidParameterValueException):
            node.declare_parameter('k_out', 2.5, descriptor('gain (1/s)', 0.5, 2.0))
        n = descriptor('count', 0, 10, integer=True)
        assert n.integer_range[0].from_value == 0 and n.integer_range[0].to_value == 10
        assert not n.floating_point_range
        c = descriptor('mode', choices=('kinematic', 'dynamic'), read_only=False)
        assert c.additional_constraints == 'one of: kinematic, dynamic' and not c.read_only
    finally:
        node.destroy_node()


def test_contract_qos() -> None:
    """Commands reliable depth 10, stop state latched, frames reliable out and newest-only in."""
    cmd, latched, img, newest = command_qos(), latched_qos(), image_qos(), newest_image_qos()
    assert (cmd.reliability, cmd.depth) == (ReliabilityPolicy.RELIABLE, 10)
    assert cmd.durability == DurabilityPolicy.VOLATILE
    assert (latched.reliability, latched.durability, latched.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 1)
    assert (img.reliability, img.depth) == (ReliabilityPolicy.RELIABLE, 5)
    assert (newest.reliability, newest.depth) == (ReliabilityPolicy.BEST_EFFORT, 1)
    assert command_qos() is not cmd, 'a fresh profile per call: no shared preset to modify'


def test_stamps_round_trip_to_the_nanosecond() -> None:
    """Seconds to stamp and back; the nanosecond field never reaches 1e9."""
    assert stamp_to_seconds(Time(sec=12, nanosec=500_000_000)) == 12.5
    for t in (0.0, 1.000000001, 1699999999.123456789, 2.9999999999):
        st = seconds_to_stamp(t)
        assert 0 <= st.nanosec < 1_000_000_000
        assert stamp_to_seconds(st) == pytest.approx(t, rel=1e-15, abs=1e-9)


def test_undeclared_overrides_are_named(ros_context) -> None:
    """Overrides the node never declares are listed; declared ones and use_sim_time are not."""
    from rclpy.parameter import Parameter

    from headchair_common.params import (UndeclaredParameterError, check_declared,
                                         undeclared_overrides)

    node = Node('override_probe', context=ros_context, parameter_overrides=[
        Parameter('gain', value=2.0), Parameter('gian', value=3.0),
        Parameter('use_sim_time', value=False)])
    try:
        node.declare_parameter('gain', 1.0)
        assert node.get_parameter('gain').value == 2.0
        assert undeclared_overrides(node) == ['gian']
        with pytest.raises(UndeclaredParameterError,
                           match=r"/override_probe declares no parameter 'gian'.*declares: gain"):
            check_declared(node)
        node.declare_parameter('gian', 0.0)
        check_declared(node)
    finally:
        node.destroy_node()
