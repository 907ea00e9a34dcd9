"""ROS wiring of CommandGuard shared by every chair end (driver_node, sim_node).

Subscribes /cmd_vel, /headchair/gate_status and the latched /headchair/estop and feeds them to
the guard. rclpy does not tell a subscriber which publisher sent a message, so attribution is by
the ROS graph: a /cmd_vel message is accepted only while every publisher on the topic belongs to
the expected controller node (name and namespace) and the subscription is matched to no more
writers than those; otherwise it is dropped, counted against the foreign node and treated as a
fault stop. A second command source (joystick, nav2) therefore has to go through a mux upstream
of dynamic_node; its mere presence on /cmd_vel holds the chair at zero. The gate heartbeat is
attributed the same way (to kinematic_node).
"""
from __future__ import annotations

from typing import Callable, ContextManager, Optional, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from headchair_msgs.msg import ControlStatus
from rclpy.node import Node
from std_msgs.msg import Bool

from headchair_common.graph import foreign_publisher
from headchair_common.params import descriptor
from headchair_common.qos import command_qos, latched_qos
from headchair_driver.conversions import twist_to_command
from headchair_driver.core import CommandGuard, GuardConfig

GuardAccess = Callable[[], ContextManager[CommandGuard]]


def declare_guard_parameters(node: Node) -> Tuple[GuardConfig, str, str]:
    """The chair end's safety parameters (all read-only); returns (config, controller, gate)."""
    spec = {
        'gate_timeout': (0.25, descriptor(
            'A gate heartbeat older than this (s), by its stamp or its arrival, holds the chair '
            'at zero and ends the activation', 0.05, 0.4)),
        'cmd_timeout': (0.2, descriptor(
            'A /cmd_vel older than this (s) is replaced by zero and ends the activation',
            0.05, 0.4)),
        'max_linear_acceleration': (1.0, descriptor(
            'Largest growth of |u| the chair end lets through (m/s^2), from the last value sent',
            0.1, 5.0)),
        'max_angular_acceleration': (3.0, descriptor(
            'Largest growth of |omega| the chair end lets through (rad/s^2)', 0.1, 15.0)),
        'controller_node': ('dynamic_node', descriptor(
            'The only node (in this namespace) whose /cmd_vel may move the chair')),
        'gate_node': ('kinematic_node', descriptor(
            'The only node (in this namespace) whose gate_status may authorise motion')),
    }
    p = {name: node.declare_parameter(name, default, desc).value
         for name, (default, desc) in spec.items()}
    config = GuardConfig(p['gate_timeout'], p['cmd_timeout'], p['max_linear_acceleration'],
                         p['max_angular_acceleration'])
    return config, p['controller_node'], p['gate_node']


def seconds(stamp: Time) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class ChairEndInputs:
    """Feeds a CommandGuard from the graph; ``access()`` yields the guard, locked if needed."""

    def __init__(self, node: Node, access: GuardAccess, controller: str, gate_node: str,
                 on_foreign: Optional[Callable[[], None]] = None) -> None:
        self._node, self._access = node, access
        self._expected = {'cmd': controller, 'gate': gate_node}
        self._on_foreign = on_foreign
        self.foreign_now: Optional[str] = None  # the foreign publisher seen on the last message
        self._cmd_sub = node.create_subscription(Twist, 'cmd_vel', self._on_cmd, command_qos())
        self._gate_sub = node.create_subscription(ControlStatus, 'headchair/gate_status',
                                                  self._on_gate, latched_qos())
        node.create_subscription(Bool, 'headchair/estop', self._on_estop, latched_qos())

    def _now(self) -> float:
        return self._node.get_clock().now().nanoseconds * 1e-9

    def _reject(self, sub, expected: str, topic: str) -> bool:
        """Drop and report a message unless its topic carries the expected publisher only."""
        foreign = foreign_publisher(self._node, sub, expected)
        self.foreign_now = foreign
        if foreign is None:
            return False
        with self._access() as guard:
            new = foreign not in guard.foreign
            count = guard.reject_foreign(foreign, self._now())
        self._node.get_logger().error(
            f'{topic} from {foreign}, not {expected}: dropped ({count} so far), chair held at '
            'zero until a fresh activation', throttle_duration_sec=1.0)
        if new and self._on_foreign is not None:
            self._on_foreign()
        return True

    def _on_cmd(self, msg: Twist) -> None:
        if self._reject(self._cmd_sub, self._expected['cmd'], 'cmd_vel'):
            return
        u, w = twist_to_command(msg)
        with self._access() as guard:
            ok = guard.command(u, w, self._now())
        if not ok:
            self._node.get_logger().error(f'non-finite /cmd_vel ({u}, {w}): commanding stop',
                                          throttle_duration_sec=1.0)

    def _on_gate(self, msg: ControlStatus) -> None:
        if self._reject(self._gate_sub, self._expected['gate'], 'gate_status'):
            return
        with self._access() as guard:
            guard.gate(msg.state, seconds(msg.header.stamp), seconds(msg.active_since),
                       msg.activation, self._now())

    def _on_estop(self, msg: Bool) -> None:
        with self._access() as guard:
            guard.estop(bool(msg.data), self._now())
        if msg.data:
            self._node.get_logger().warning('/headchair/estop engaged: commanding zero')

    def diagnostic_status(self, name: str) -> DiagnosticStatus:
        """The guard's state for /diagnostics.

        ERROR while a foreign publisher is on a guarded topic, WARN while holding zero, OK
        while armed; every foreign node with its count.
        """
        with self._access() as guard:
            out, foreign = guard.last, dict(guard.foreign)
            armed_after, fault = guard.armed_after, guard.fault_reason
        st = DiagnosticStatus()
        st.name, st.hardware_id = name, self._node.get_fully_qualified_name()
        if self.foreign_now is not None:
            st.level = DiagnosticStatus.ERROR
            st.message = f'foreign publisher {self.foreign_now}: commands dropped, holding zero'
        elif not out.armed:
            st.level, st.message = DiagnosticStatus.WARN, f'holding zero: {out.reason}'
        else:
            st.level, st.message = DiagnosticStatus.OK, 'armed'
        values = {'armed': out.armed, 'reason': out.reason, 'armed_after': f'{armed_after:.3f}',
                  'last_fault_stop': fault, 'foreign_publishers': len(foreign)}
        values.update({f'foreign {node}': n for node, n in foreign.items()})
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return st
