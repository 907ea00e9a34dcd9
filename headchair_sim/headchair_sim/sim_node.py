"""sim_node: the paper's wheelchair (Eq. 28-29) as a stand-in for driver_node and a real chair.

Same topics and chair-end rules as driver_node (CommandGuard through ChairEndInputs:
only dynamic_node's /cmd_vel, only under a fresh gate activation that began after this process
started, ramped from zero): consumes /cmd_vel as (u_ref^d, omega_ref^d), publishes /odom,
/headchair/chair_state (link_state LINK_SIMULATED) at ``rate`` and the guard on /diagnostics.
Paced by the wall clock: every tick integrates the real elapsed time (RK4 sub-steps <= 5 ms inside
dynamics.step), so a late tick never slows simulated time down.
"""
from __future__ import annotations

import contextlib
import time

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
from headchair_driver.conversions import (ODOM_VARIANCE, chair_state_msg, odom_transform,
                                          odometry_msg)
from headchair_driver.core import CommandGuard
from headchair_sim.core.dynamics import ChairParams
from headchair_sim.core.simulated_chair import SimulatedChair


class SimNode(Node):
    """Simulated chair base on the driver's topics."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        p = self._declare_parameters()
        guard_config, controller, gate_node = declare_guard_parameters(self)
        params = ChairParams(a=p['a']).scaled(tuple(p['theta_scale']))
        period = 1.0 / p['rate']
        self._chair = SimulatedChair(params, guard_config.cmd_timeout, tuple(p['velocity_noise']),
                                     tuple(p['disturbance']), tuple(p['start_pose']), p['seed'])
        self._guard = CommandGuard(guard_config, self._seconds())
        self._frames = (p['odom_frame'], p['base_frame'])
        self._state_pub = self.create_publisher(ChairState, 'headchair/chair_state', command_qos())
        self._odom_pub = self.create_publisher(OdometryMsg, 'odom', command_qos())
        self._tf_pub = self.create_publisher(TFMessage, 'tf', tf_qos())
        # The twist's variance is the model's own velocity noise (floored: never claim certainty).
        su, sw = (max(float(s), 1e-3) for s in p['velocity_noise'])
        self._variance = (*ODOM_VARIANCE[:2], su ** 2, sw ** 2)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self._inputs = ChairEndInputs(self, lambda: contextlib.nullcontext(self._guard),
                                      controller, gate_node, self._publish_diagnostics)
        # Stamps are the start time on the ROS clock plus steady elapsed time: each stamp is then
        # exactly the model time it reports, whatever the scheduler does between two clock reads.
        self._t0 = time.monotonic()
        self._stamp0 = self.get_clock().now()
        self._chair.advance(self._t0)
        self.create_timer(period, self._tick)
        self.create_timer(1.0, self._publish_diagnostics)

    def _declare_parameters(self) -> dict:
        spec = {
            'rate': (50.0, descriptor('/odom and ChairState rate, one model step per tick (Hz)',
                                      10.0, 200.0)),
            'a': (0.2, descriptor('Point of interest ahead of the wheel axle, Eq. 28 (m)',
                                  0.0, 2.0)),
            'theta_scale': ([1.0] * 6, descriptor(
                'Multipliers of the paper theta_1..6 (model mismatch); 6 values')),
            'velocity_noise': ([0.0, 0.0], descriptor(
                'Std of the measured u (m/s) and omega (rad/s); 2 values >= 0')),
            'disturbance': ([0.0] * 4, descriptor(
                'delta_x, delta_y (m/s), delta_u (m/s^2), delta_omega (rad/s^2) of Eq. 28-29')),
            'start_pose': ([0.0, 0.0, 0.0], descriptor(
                'base_link x (m), y (m), yaw (rad) at start')),
            'seed': (0, descriptor('Seed of the velocity noise', 0, 2 ** 31 - 1, integer=True)),
            'odom_frame': ('odom', descriptor('frame_id of /odom')),
            'base_frame': ('base_link', descriptor('child_frame_id of /odom: wheel-axle midpoint')),
        }
        values = {name: self.declare_parameter(name, default, desc).value
                  for name, (default, desc) in spec.items()}
        for name, n in (('theta_scale', 6), ('velocity_noise', 2), ('disturbance', 4),
                        ('start_pose', 3)):
            if len(values[name]) != n:
                raise ValueError(f'parameter {name} needs {n} values, got {list(values[name])}')
        return values

    def _seconds(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _tick(self) -> None:
        """Integrate the interval that just ended, then hold the guard's output until the next.

        A zero-order hold, as a chair applies a command until the next one.
        """
        now = time.monotonic()
        s = self._chair.advance(now)
        t = self._stamp0 + Duration(nanoseconds=round((now - self._t0) * 1e9))
        out = self._guard.step(t.nanoseconds * 1e-9)  # the ramp runs on the model's own time
        self._chair.set_command(out.u, out.omega, now)
        stamp = t.to_msg()
        faults = out.faults  # the guard's FAULT_NOT_ARMED / FAULT_CMD_TIMEOUT
        self._state_pub.publish(chair_state_msg(stamp, s.u, s.omega, ChairState.LINK_SIMULATED,
                                                faults))
        odom = odometry_msg(stamp, s.x, s.y, s.yaw, s.u, s.omega, *self._frames, self._variance)
        self._odom_pub.publish(odom)
        self._tf_pub.publish(odom_transform(odom))

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [self._inputs.diagnostic_status('sim_node: command guard')]
        self._diag_pub.publish(msg)


def main(args=None) -> None:
    run_node('sim_node', SimNode, args)


if __name__ == '__main__':
    main()
