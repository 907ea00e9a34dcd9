"""Fixtures for the chair tests: an in-process pty emulator and a /cmd_vel source node."""
from __future__ import annotations

from typing import Iterator, Optional, Tuple

import pytest
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from headchair_sim.chair_emulator import ChairEmulator


class CmdSource(Node):
    """Publishes ``command`` on /cmd_vel at 20 Hz while it is not None (like headchair_control)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('cmd_source', **kwargs)
        self.command: Optional[Tuple[float, float]] = None
        self.pub = self.create_publisher(
            Twist, '/cmd_vel', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_timer(0.05, self.publish_now)

    def publish_now(self) -> None:
        if self.command is not None:
            msg = Twist()
            msg.linear.x, msg.angular.z = self.command
            self.pub.publish(msg)


@pytest.fixture
def cmd_source(spinner) -> CmdSource:
    return spinner.add(CmdSource(context=spinner.context))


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
