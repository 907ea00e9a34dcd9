"""driver_node: /cmd_vel to the wheelchair over a serial port; measured state back to ROS.

Wiring only: SerialWorker owns the port, HostLink the protocol rules (handshake, link health,
zero first after every reconnect, counters) and CommandGuard the chair-end safety rules (only a
fresh gate activation that began after the link came up moves the chair; see ChairEndInputs for
the inputs). A plain Node, not a lifecycle node: the chair is safe in every state this node can
be in (no fresh armed command means zero), so there is no "inactive but connected" state worth
the extra machinery.
"""
from __future__ import annotations

import math
import threading
import time
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from headchair_msgs.msg import ChairState
from nav_msgs.msg import Odometry as OdometryMsg
from tf2_msgs.msg import TFMessage
from rclpy.duration import Duration
from rclpy.node import Node

from headchair_common.params import descriptor
from headchair_common.process import run_node
from headchair_common.qos import command_qos, tf_qos
from headchair_driver.chair_end import ChairEndInputs, declare_guard_parameters
from headchair_driver.conversions import (LINK_STATE, chair_state_msg, diagnostic_status,
                                          odom_transform, odometry_msg)
from headchair_driver.core import (CommandGuard, HostLink, LinkSnapshot, LinkState, LinkTiming,
                                   Odometry, Telemetry)
from headchair_driver.serial_worker import SerialWorker


class DriverNode(Node):
    """Bridges /cmd_vel, /odom, /headchair/chair_state and /diagnostics to the chair's port."""

    def __init__(self, **kwargs) -> None:
        super().__init__('driver_node', **kwargs)
        p = self._declare_parameters()
        guard_config, controller, gate_node = declare_guard_parameters(self)
        self._port = p['port']
        self._frames = (p['odom_frame'], p['base_frame'])
        self._odom = Odometry()
        self._last_tm_at: Optional[float] = None
        self._odom_lock = threading.Lock()
        self._state_pub = self.create_publisher(ChairState, 'headchair/chair_state', command_qos())
        self._odom_pub = self.create_publisher(OdometryMsg, 'odom', command_qos())
        self._tf_pub = self.create_publisher(TFMessage, 'tf', tf_qos())
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        timing = LinkTiming(telemetry_timeout=p['telemetry_timeout'])
        clock = self._seconds
        self._worker = SerialWorker(self._port, p['baud'], HostLink(timing), p['command_rate'],
                                    self._on_telemetry, self._on_link_event,
                                    (p['reconnect_backoff_min'], p['reconnect_backoff_max']),
                                    CommandGuard(guard_config, clock()), clock)
        self._inputs = ChairEndInputs(self, self._worker.guard, controller, gate_node,
                                      self._publish_diagnostics)
        self.create_timer(0.1, self._publish_link_down)
        self.create_timer(1.0, self._publish_diagnostics)
        self._worker.start()

    def _declare_parameters(self) -> dict:
        spec = {
            'port': ('/dev/ttyUSB0', descriptor(
                'Serial device of the chair (e.g. /dev/ttyUSB0) or a chair_emulator --link path')),
            'baud': (115200, descriptor('Baud rate, 8N1 (pseudo-terminals ignore it)',
                                        1200, 4000000, integer=True)),
            'command_rate': (50.0, descriptor('CMD_VEL frames sent per second (Hz)', 1.0, 200.0)),
            'telemetry_timeout': (0.5, descriptor(
                'No chair telemetry, or no run of the serial loop, for this long (s) raises '
                'FAULT_LINK and re-handshakes',
                0.1, 5.0)),
            'reconnect_backoff_min': (0.1, descriptor(
                'First retry delay (s) after the port fails; doubles per failure', 0.01, 5.0)),
            'reconnect_backoff_max': (2.0, descriptor('Retry delay cap (s)', 0.1, 30.0)),
            'odom_frame': ('odom', descriptor('frame_id of /odom')),
            'base_frame': ('base_link', descriptor(
                'child_frame_id of /odom: the wheel-axle midpoint')),
        }
        return {name: self.declare_parameter(name, default, desc).value
                for name, (default, desc) in spec.items()}

    def _seconds(self) -> float:
        """The guard's clock: the ROS clock the gate stamps its heartbeat with (any thread)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_telemetry(self, tm: Telemetry, now: float, snap: LinkSnapshot) -> None:
        """Runs on the serial thread: integrate odometry and publish the fresh measurement."""
        if not self.context.ok():
            return  # shutting down (SIGINT): the serial thread still owes the chair a last zero
        try:
            self._publish_measurement(tm, now, snap)
        except Exception:  # noqa: BLE001 - only the shutdown race may end up here
            if self.context.ok():
                raise

    def _publish_measurement(self, tm: Telemetry, now: float, snap: LinkSnapshot) -> None:
        with self._odom_lock:
            if self._last_tm_at is not None:
                self._odom.update(tm.u, tm.omega, now - self._last_tm_at)
            self._last_tm_at = now
            # Stamped when the bytes were read, not when published: after a freeze between the
            # two, the message must not claim a state at a time the link no longer had it.
            stamp = (self.get_clock().now()
                     - Duration(nanoseconds=round((time.monotonic() - now) * 1e9))).to_msg()
            o = self._odom
            odom = odometry_msg(stamp, o.x, o.y, o.yaw, tm.u, tm.omega, *self._frames)
        self._state_pub.publish(chair_state_msg(stamp, tm.u, tm.omega,
                                                LINK_STATE[snap.state], snap.faults))
        self._odom_pub.publish(odom)
        self._tf_pub.publish(odom_transform(odom))

    def _publish_link_down(self) -> None:
        """While no telemetry flows, say so at 10 Hz; the velocity is unknown (NaN), not zero."""
        snap = self._worker.snapshot()
        if snap.state is LinkState.CONNECTED:
            return
        with self._odom_lock:
            self._last_tm_at = None  # do not bridge the outage with odometry
        self._state_pub.publish(chair_state_msg(self.get_clock().now().to_msg(), math.nan,
                                                math.nan, LINK_STATE[snap.state], snap.faults))

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [diagnostic_status(self._worker.snapshot(), self._port),
                      self._inputs.diagnostic_status('headchair_driver: command guard')]
        self._diag_pub.publish(msg)

    def _on_link_event(self, severity: str, text: str) -> None:
        # One call site per severity: rclpy refuses a severity change at the same call site.
        if severity == 'info':
            self.get_logger().info(text)
        elif severity == 'warn':
            self.get_logger().warning(text)
        else:
            self.get_logger().error(text)

    def destroy_node(self) -> None:
        self._worker.stop()
        super().destroy_node()


def main(args=None) -> None:
    run_node('driver_node', DriverNode, args)


if __name__ == '__main__':
    main()
