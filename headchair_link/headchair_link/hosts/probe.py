"""Probe of one emulated host: every message of interest as a JSON line, plus an enable button.

Run inside a host (``python -m headchair_link.hosts.probe DIR``); writes ``DIR/probe.jsonl``,
one line ``[topic, receive wall time, stamp, value, value]`` per message, and when the file
``DIR/enable`` appears calls ``headchair/enable`` true (a user pressing enable), then removes it.
Wall clock on both sides: the emulated hosts share the machine's clock.
"""
from __future__ import annotations

import json
import os
import pathlib
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from headchair_common.process import ros_process
from headchair_msgs.msg import ControlStatus, HeadAngles
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage
from std_srvs.srv import SetBool


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


class Probe(Node):
    """Subscribes locally and writes what it sees."""

    def __init__(self, out: pathlib.Path) -> None:
        super().__init__('headchair_probe')
        self._dir = out
        self._f = open(out / 'probe.jsonl', 'a', buffering=1)
        best = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        angles = {'homography': 'headchair/pose/homography', 'flow': 'headchair/pose/flow',
                  'head': 'headchair/head'}
        for short, topic in angles.items():
            self.create_subscription(HeadAngles, topic, lambda m, s=short: self._w(
                s, _stamp(m.header), m.alpha, m.beta), 10)
        self.create_subscription(CompressedImage, 'camera/image_raw/compressed', lambda m: self._w(
            'jpeg', _stamp(m.header), len(m.data), 0), best)
        self.create_subscription(TwistStamped, 'headchair/cmd_vel_stamped', lambda m: self._w(
            'cmd_stamped', _stamp(m.header), m.twist.linear.x, m.twist.angular.z), 10)
        self.create_subscription(Twist, 'cmd_vel', lambda m: self._w(
            'cmd', 0.0, m.linear.x, m.angular.z), 10)
        self.create_subscription(Odometry, 'odom', lambda m: self._w(
            'odom', _stamp(m.header), m.twist.twist.linear.x, m.twist.twist.angular.z), 10)
        self.create_subscription(ControlStatus, 'headchair/control_status', lambda m: self._w(
            'status', 0.0, int(m.state), m.reason), 10)
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, 10)
        self._enable = self.create_client(SetBool, 'headchair/enable')
        self._pending = None
        self.create_timer(0.05, self._button)

    def _w(self, topic: str, stamp: float, a, b) -> None:
        self._f.write(json.dumps([topic, time.time(), stamp, a, b]) + '\n')

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith('headchair_link'):
                self._w('link', 0.0, ord(st.level), {kv.key: kv.value for kv in st.values})

    def _button(self) -> None:
        req = self._dir / 'enable'
        if self._pending is None and req.exists() and self._enable.service_is_ready():
            req.unlink()
            self._pending = self._enable.call_async(SetBool.Request(data=True))
            self._pending.add_done_callback(self._done)

    def _done(self, future) -> None:
        self._pending = None
        res = future.result()
        self._w('enable', 0.0, bool(res and res.success), res.message if res else 'failed')


def main() -> None:
    """Entry point: ``python -m headchair_link.hosts.probe DIR``."""
    out = pathlib.Path(sys.argv[1])
    os.makedirs(out, exist_ok=True)
    with ros_process(sys.argv[:1]):
        node = Probe(out)
        try:
            rclpy.spin(node)
        finally:
            node.destroy_node()


if __name__ == '__main__':
    main()
