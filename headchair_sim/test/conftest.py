"""Fixtures for the chair tests: an in-process pty emulator, the controller and gate stand-ins.

The chair end obeys only the node named dynamic_node on /cmd_vel and only a fresh activation of
the gate heartbeat (kinematic_node's headchair/gate_status); the stand-ins below carry those names
and publish what the contract (docs/safety-chair.md) says the real nodes publish.
"""
from __future__ import annotations

import time
from typing import Iterator, Optional, Tuple

import pytest
from geometry_msgs.msg import Twist
from headchair_msgs.msg import ChairState, ControlStatus
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from headchair_common.qos import latched_qos
from headchair_sim.chair_emulator import ChairEmulator

REARM_AFTER = 0.3  # s of FAULT_NOT_ARMED before the gate stand-in activates again (contract)


class GateStandIn(Node):
    """kinematic_node's gate heartbeat: ControlStatus at 20 Hz and on every change, stamped now.

    With ``rearm`` it behaves like the real gate with the head at neutral: while ACTIVE, a chair
    end reporting FAULT_NOT_ARMED for REARM_AFTER makes it leave ACTIVE and enter it again (a new
    ``active_since``); without, an activation happens only when a test calls activate().
    """

    def __init__(self, active: bool = True, **kwargs) -> None:
        super().__init__('kinematic_node', **kwargs)
        self.state = ControlStatus.STATE_DISABLED
        self.active_since = self.get_clock().now().to_msg()
        self.activation = 0
        self.rearm = True
        self.beating = True
        self.last_beat = -1.0
        self.activations: list = []  # monotonic time of every activation
        self._not_armed_since: Optional[float] = None
        self.pub = self.create_publisher(ControlStatus, '/headchair/gate_status', latched_qos())
        self.create_subscription(ChairState, '/headchair/chair_state', self._on_chair, 50)
        self.create_timer(0.05, self.publish_now)
        if active:
            self.activate()

    def activate(self) -> None:
        self.state = ControlStatus.STATE_ACTIVE
        self.active_since = self.get_clock().now().to_msg()
        self.activation += 1
        self.activations.append(time.monotonic())
        self._not_armed_since = None
        self.publish_now()

    def set_state(self, state: int) -> None:
        self.state = state
        self.publish_now()

    def publish_now(self) -> None:
        if not self.beating:
            return
        self.last_beat = time.monotonic()
        msg = ControlStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.state = self.state
        msg.calibrated = msg.enabled = self.state >= ControlStatus.STATE_WAIT_NEUTRAL
        if self.state == ControlStatus.STATE_ACTIVE:
            msg.active_since = self.active_since
        msg.activation = self.activation
        self.pub.publish(msg)

    def _on_chair(self, msg: ChairState) -> None:
        if not (self.rearm and self.state == ControlStatus.STATE_ACTIVE
                and msg.fault_flags & ChairState.FAULT_NOT_ARMED):
            self._not_armed_since = None
            return
        now = time.monotonic()
        if self._not_armed_since is None:
            self._not_armed_since = now
        elif now - self._not_armed_since > REARM_AFTER:
            self.activate()


class CmdSource(Node):
    """dynamic_node stand-in.

    ``command`` on /cmd_vel at 20 Hz while it is not None; ``gate`` is the gate heartbeat
    stand-in (ACTIVE, re-arming) that every chair end needs to move.
    """

    def __init__(self, name: str = 'dynamic_node', **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.command: Optional[Tuple[float, float]] = None
        self.gate: Optional[GateStandIn] = None
        self.pub = self.create_publisher(
            Twist, '/cmd_vel', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_timer(0.05, self.publish_now)

    def publish_now(self) -> None:
        if self.command is not None:
            msg = Twist()
            msg.linear.x, msg.angular.z = self.command
            self.pub.publish(msg)


@pytest.fixture
def gate(spinner) -> GateStandIn:
    return spinner.add(GateStandIn(context=spinner.context))


@pytest.fixture
def cmd_source(spinner, gate) -> CmdSource:
    src = spinner.add(CmdSource(context=spinner.context))
    src.gate = gate
    return src


@pytest.fixture
def chair_link(tmp_path) -> str:
    return str(tmp_path / 'chair')


@pytest.fixture
def emulator(chair_link) -> Iterator[ChairEmulator]:
    em = ChairEmulator(link=chair_link).start()
    try:
        yield em
    finally:
        em.close()
