"""dynamic_node: the stamped reference + /odom -> /cmd_vel (Eq. 32-34) behind the output safety.

A fixed-rate timer (not the input callbacks) runs DriveController, so stale inputs are noticed even
when nothing arrives. It follows only the stamped reference, judged by the camera stamp it carries
(a backlog after a freeze is old), and only while the gate allows it (GatePermit: a fresh ACTIVE
heartbeat on /headchair/gate_status whose activation began after this node started and after its
loop last stalled). The plain /headchair/cmd_vel_ref is for plotting and is never followed: another
command source has to come through a documented mux upstream. /headchair/control_status merges the
kinematic gate's state with this node's own faults.
"""
from __future__ import annotations

import math
from typing import Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from headchair_msgs.msg import ControlStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Bool

from headchair_common.graph import foreign_publisher
from headchair_common.process import run_node
from headchair_common.stamps import stamp_to_seconds as stamp_s
from headchair_control import conversions as cv
from headchair_control.core import (PAPER_THETA, AxisLimits, CompensationParams, DriveController,
                                    DriveOutput, DriveParams, DriveState, GatePermit, GateState)
from headchair_control.parameters import declare
from headchair_common.qos import command_qos, latched_qos


class DynamicNode(Node):
    """Thin ROS wiring around DriveController."""

    def __init__(self, **kwargs) -> None:
        super().__init__('dynamic_node', **kwargs)
        params, rate, status_rate, gate_timeout = self._declare()
        self._drive = DriveController(params)
        self._permit = GatePermit(gate_timeout, self._now())
        # A loop gap longer than the heartbeat's freshness budget: what was allowed before is not
        # known to hold now. Shorter gaps (a loaded machine) leave every input within its budget.
        self._stall_s = max(5.0 / rate, gate_timeout)
        self._last_tick: Optional[float] = None
        self._stamp = Time()
        self._gate: Optional[ControlStatus] = None
        self._estop = False
        self._last_key: Optional[tuple] = None
        self._last_out = DriveOutput(0.0, 0.0, DriveState.NO_REFERENCE, 'starting')
        self._pub_cmd = self.create_publisher(Twist, 'cmd_vel', command_qos())
        self._pub_cmd_st = self.create_publisher(TwistStamped, 'headchair/cmd_vel_stamped',
                                                 command_qos())
        self._pub_status = self.create_publisher(ControlStatus, 'headchair/control_status',
                                                 latched_qos())
        self._pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self._ref_sub = self.create_subscription(TwistStamped, 'headchair/cmd_vel_ref_stamped',
                                                 self._on_ref_stamped, command_qos())
        self.create_subscription(Odometry, 'odom', self._on_odom, command_qos())
        self.create_subscription(Bool, 'headchair/estop', self._on_estop, latched_qos())
        self.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                 latched_qos())
        self.create_timer(1.0 / rate, self._on_tick)
        self.create_timer(1.0 / status_rate, lambda: self._publish_status(True))

    def _declare(self) -> tuple:
        theta = declare(self, 'theta', list(PAPER_THETA), 'theta_1..theta_6 of the Eq. 29 chair '
                        'model (theta_1, theta_2 in s; others unitless)')
        comp = CompensationParams(
            theta=tuple(float(x) for x in theta),
            k_u=declare(self, 'k_u', 5.0, 'linear tracking gain of sigma_1 (1/s); the paper '
                        'uses 0.9', 0.05, 20.0),
            k_omega=declare(self, 'k_omega', 8.0, 'angular tracking gain of sigma_2 (1/s); the '
                            'paper uses 0.2, unstable for a 5 % theta_6 error', 0.05, 20.0))
        linear = AxisLimits(
            max_velocity=declare(self, 'max_linear_velocity', 0.2, 'largest forward command '
                                 '(m/s)', 0.01, 1.5),
            min_velocity=declare(self, 'min_linear_velocity', 0.0, 'most negative linear command '
                                 '(m/s); 0 = never reverse', -0.5, 0.0),
            accel=declare(self, 'max_linear_acceleration', 0.5, 'largest growth rate of |u| '
                          '(m/s^2)', 0.05, 3.0),
            decel=declare(self, 'max_linear_deceleration', 2.0, 'largest braking rate of |u| '
                          '(m/s^2); sets the stop time after face loss', 0.1, 5.0))
        w_max = declare(self, 'max_angular_velocity', 0.6, 'largest |omega| command (rad/s)',
                        0.05, 3.0)
        angular = AxisLimits(
            max_velocity=w_max, min_velocity=-w_max,
            accel=declare(self, 'max_angular_acceleration', 1.5, 'largest growth rate of |omega| '
                          '(rad/s^2)', 0.1, 10.0),
            decel=declare(self, 'max_angular_deceleration', 10.0, 'largest braking rate of '
                          '|omega| (rad/s^2); sets the stop time after face loss', 0.1, 20.0))
        params = DriveParams(
            compensation=comp, linear=linear, angular=angular,
            compensate=declare(self, 'compensate', True, 'apply the Eq. 32-34 dynamic '
                               'compensation (false: send the reference itself)'),
            derivative_tau=declare(self, 'derivative_tau', 0.05, 'low-pass time constant of the '
                                   'reference derivative (s)', 0.0, 1.0),
            odom_timeout=declare(self, 'odom_timeout', 0.5, '/odom older than this stops the '
                                 'chair at once (s)', 0.05, 2.0),
            ref_timeout=declare(self, 'ref_timeout', 0.2, 'a reference whose camera stamp is '
                                'older than this ramps the chair to zero (s)', 0.05, 2.0))
        rate = declare(self, 'control_rate', 50.0, 'fixed control loop rate (Hz)', 10.0, 500.0)
        status_rate = declare(self, 'status_rate', 1.0, 'periodic status/diagnostics rate (Hz)',
                              0.1, 10.0)
        gate_timeout = declare(self, 'gate_timeout', 0.25, 'a /headchair/gate_status older than '
                               'this by its stamp allows no motion (s)', 0.05, 1.0)
        return params, rate, status_rate, gate_timeout

    # --- inputs -------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_ref_stamped(self, msg: TwistStamped) -> None:
        foreign = foreign_publisher(self, self._ref_sub, 'kinematic_node')
        if foreign is not None:  # a second command source: hold zero until it is gone
            self.get_logger().error(f'headchair/cmd_vel_ref_stamped from {foreign}, not '
                                    'kinematic_node: reference dropped, ramping to zero',
                                    throttle_duration_sec=1.0)
            self._permit.fault(self._now(), f'foreign reference publisher {foreign}')
            return
        self._stamp = msg.header.stamp
        stamp = stamp_s(msg.header.stamp)
        self._drive.set_reference(self._now(), msg.twist.linear.x, msg.twist.angular.z,
                                  stamp if stamp > 0.0 else -math.inf)

    def _on_odom(self, msg: Odometry) -> None:
        self._drive.set_odometry(self._now(), msg.twist.twist.linear.x, msg.twist.twist.angular.z)

    def _on_estop(self, msg: Bool) -> None:
        self._estop = bool(msg.data)
        self._drive.set_estop(self._estop)
        if self._estop:  # zero at once, not at the next tick
            self._on_tick()

    def _on_gate(self, msg: ControlStatus) -> None:
        self._gate = msg
        self._permit.on_status(stamp_s(msg.header.stamp), msg.state, stamp_s(msg.active_since),
                               msg.activation)

    def _on_tick(self) -> None:
        t = self._now()
        if self._last_tick is not None and t - self._last_tick > self._stall_s:
            # The loop did not run (process frozen, machine stalled): what the gate allowed
            # before is not known to hold now, so wait for a new activation.
            self._permit.fault(t, f'control loop stalled {t - self._last_tick:.2f} s')
            self.get_logger().error(f'control loop stalled {t - self._last_tick:.2f} s: no motion '
                                    'until the gate activates again')
        self._last_tick = t
        self._drive.set_permission(*self._permit.check(t))
        out = self._drive.tick(t)
        self._last_out = out
        self._pub_cmd.publish(cv.twist(out.u_cmd, out.omega_cmd))
        self._pub_cmd_st.publish(cv.twist_stamped(out.u_cmd, out.omega_cmd, self._stamp,
                                                  'base_link'))
        self._publish_status(False)

    # --- status -------------------------------------------------------------------------------
    def _merged(self) -> tuple:
        out, gate = self._last_out, self._gate
        if out.state is DriveState.ESTOP:
            return GateState.ESTOP, out.reason
        if out.state is DriveState.NOT_PERMITTED and gate is not None and gate.state not in (
                GateState.ACTIVE, GateState.STOPPING):
            return GateState(gate.state), gate.reason  # the gate's own state says it best
        if out.state is not DriveState.TRACKING:
            return GateState.STOPPING, out.reason
        if gate is None:
            return GateState.ACTIVE, 'tracking /headchair/cmd_vel_ref (no gate status seen)'
        return GateState(gate.state), gate.reason

    def _publish_status(self, periodic: bool) -> None:
        state, reason = self._merged()
        key = (state, reason, self._permit.following)  # the gate reads the activation
        changed = key != self._last_key
        if not (changed or periodic):
            return
        out = self._last_out
        error = out.state is DriveState.INVALID_INPUT
        if changed:
            text = f'control {state.name}: {reason}'
            if error:  # one call site per severity (rclpy refuses mixed severities per site)
                self.get_logger().error(text)
            elif state in (GateState.STOPPING, GateState.ESTOP):
                self.get_logger().warn(text)
            else:
                self.get_logger().info(text)
            self._last_key = key
        gate = self._gate
        calibrated = bool(gate.calibrated) if gate else False
        enabled = bool(gate.enabled) if gate else False
        estop = self._estop or bool(gate.estop if gate else False)
        now = self.get_clock().now().to_msg()
        self._pub_status.publish(cv.control_status(
            now, state, reason, calibrated, enabled, estop, self._stamp, out.u_cmd, out.omega_cmd,
            stamp_s(gate.active_since) or None if gate else None, self._permit.following))
        self._pub_diag.publish(cv.diagnostics(now, 'headchair_control: dynamic output',
                                              self.get_name(), state, reason, {
                                                  'drive_state': out.state.value,
                                                  'u_cmd': f'{out.u_cmd:.3f}',
                                                  'omega_cmd': f'{out.omega_cmd:.3f}'}, error))


def main(args=None) -> None:
    """Run dynamic_node until shutdown."""
    run_node('dynamic_node', DynamicNode, args)


if __name__ == '__main__':
    main()
