"""kinematic_node: /headchair/head -> /headchair/cmd_vel_ref through the safety gate (Eq. 30-31).

Owns /headchair/calibrate and /headchair/enable; publishes the gate's state on
/headchair/gate_status (ControlStatus, latched) on every change and as a heartbeat at
``status_rate`` (20 Hz), stamped with this node's clock: dynamic_node and the chair end move
the chair only while that heartbeat is fresh and says ACTIVE with an activation newer than their
own last fault. Listens to /headchair/chair_state and dynamic_node's /headchair/control_status:
a later stage holding zero while the gate follows ends the following (the head must come back
near neutral, which is a new activation). Calibration is refused while
enabled: a new neutral under a moving chair would change what the head commands.
"""
from __future__ import annotations

import math
from typing import Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from headchair_msgs.msg import ChairState, ControlStatus, HeadAngles
from nav_msgs.msg import Odometry
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from headchair_common.process import run_node
from headchair_common.stamps import stamp_to_seconds as stamp_s
from headchair_control import conversions as cv
from headchair_control.core import (CalibrationResult, CameraMount, GateOutput, GateParams,
                                    KinematicParams, NeutralCalibrator, SafetyGate)
from headchair_control.parameters import declare
from headchair_common.qos import command_qos, latched_qos

DEG = math.pi / 180.0
# Chair-end faults that hold the chair at zero (ChairState): following them would be following
# a chair that does not move, and resuming when they clear would be a lurch.
_HOLDING_FAULTS = (('FAULT_NOT_ARMED', ChairState.FAULT_NOT_ARMED),
                   ('FAULT_LINK', ChairState.FAULT_LINK),
                   ('FAULT_CMD_TIMEOUT', ChairState.FAULT_CMD_TIMEOUT),
                   ('FAULT_ESTOP', ChairState.FAULT_ESTOP))


class KinematicNode(Node):
    """Thin ROS wiring around SafetyGate and NeutralCalibrator."""

    def __init__(self, **kwargs) -> None:
        super().__init__('kinematic_node', **kwargs)
        kin, gate, calib, self._rate, status_rate = self._declare()
        self._diag_every = max(1, int(round(status_rate)))  # /diagnostics at ~1 Hz
        self._beats = 0
        self._mount = kin.camera_mount
        self._gate = SafetyGate(kin, gate)
        self._calib = calib
        self._calib_future: Optional[Future] = None
        self._stamp = Time()
        self._last_pub = -math.inf
        self._last_key: Optional[tuple] = None
        self._pub_ref = self.create_publisher(Twist, 'headchair/cmd_vel_ref', command_qos())
        self._pub_ref_st = self.create_publisher(TwistStamped, 'headchair/cmd_vel_ref_stamped',
                                                 command_qos())
        self._pub_status = self.create_publisher(ControlStatus, 'headchair/gate_status',
                                                 latched_qos())
        self._pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self.create_subscription(HeadAngles, 'headchair/head', self._on_head, command_qos())
        self.create_subscription(Bool, 'headchair/estop', self._on_estop, latched_qos())
        self.create_subscription(ChairState, 'headchair/chair_state', self._on_chair_state,
                                 command_qos())
        self.create_subscription(ControlStatus, 'headchair/control_status', self._on_control,
                                 latched_qos())
        if self._mount is CameraMount.WORLD:
            self.create_subscription(Odometry, 'odom', self._on_odom, command_qos())
        services = MutuallyExclusiveCallbackGroup()  # the calibration awaits head callbacks
        self.create_service(Trigger, 'headchair/calibrate', self._on_calibrate,
                            callback_group=services)
        self.create_service(SetBool, 'headchair/enable', self._on_enable,
                            callback_group=services)
        self.create_timer(1.0 / self._rate, self._on_timer)
        self.create_timer(1.0 / status_rate, lambda: self._publish_status(self._output(), True))
        self._publish_status(self._output(), True)

    def _declare(self) -> tuple:
        mount = declare(self, 'camera_mount', 'chair', 'chair: camera fixed to the chair, '
                        'psi_tilde = beta; world: camera fixed in the room, psi_tilde = beta - psi '
                        '(psi from /odom, relative to the heading at calibration)',
                        choices=('chair', 'world'))
        kin = KinematicParams(
            k=declare(self, 'k', 4.0, 'angular gain of omega_ref = k tanh(psi_tilde) (rad/s)',
                      0.0, 10.0),
            v=declare(self, 'v', 0.1, 'linear speed V with the head forward and straight (m/s)',
                      0.0, 1.0),
            camera_mount=CameraMount(mount),
            alpha_go=declare(self, 'alpha_go', 5.0 * DEG, 'pitch above neutral that starts '
                             'forward motion (rad)', 0.0, 0.5),
            alpha_stop=declare(self, 'alpha_stop', 2.0 * DEG, 'pitch above neutral below which '
                               'forward motion stops; < alpha_go (rad)', -0.5, 0.5),
            beta_dead_zone=declare(self, 'beta_dead_zone', 4.0 * DEG, 'half-width of the '
                                   'no-turn zone around neutral yaw (rad)', 0.0, 0.5))
        gate = GateParams(
            head_timeout=declare(self, 'head_timeout', 0.2, 'the reference is exactly zero this '
                                 'long after the camera stamp of the last valid head pose (s)',
                                 0.05, 0.3),
            loss_ramp=declare(self, 'loss_ramp', 0.06, 'length of the fade to zero that ends at '
                              'head_timeout, or starts at the stamp of an invalid pose (s)', 0.01,
                              0.3),
            max_head_age=declare(self, 'max_head_age', 0.15, 'a head pose older than this by its '
                                 'camera stamp when it arrives is refused (s)', 0.01, 0.3),
            chair_fault_grace=declare(self, 'chair_fault_grace', 0.3, 'the chair end holding '
                                      'zero this long while following ends the following (s)',
                                      0.05, 2.0),
            neutral_tolerance=declare(self, 'neutral_tolerance', 4.0 * DEG, 'resume only with '
                                      '|alpha|, |beta| from neutral below this (rad)', 0.01, 0.3),
            heading_timeout=declare(self, 'heading_timeout', 0.5, 'camera_mount=world: max age '
                                    'of the /odom heading (s)', 0.05, 2.0))
        calib = NeutralCalibrator(
            duration=declare(self, 'calibration_duration', 1.0, 'time the head must stay still '
                             'for the neutral average (s)', 0.2, 5.0),
            still_tolerance=declare(self, 'calibration_still_tolerance', 4.0 * DEG, 'largest '
                                    'peak-to-peak alpha or beta during calibration (rad)',
                                    0.005, 0.3),
            max_gap=2.0 * gate.head_timeout)  # the output is zero while calibrating
        rate = declare(self, 'publish_rate', 50.0, 'watchdog and reference rate (Hz)', 10.0, 200.0)
        status_rate = declare(self, 'status_rate', 20.0, 'heartbeat rate of '
                              '/headchair/gate_status (Hz); /diagnostics at ~1 Hz', 1.0, 100.0)
        return kin, gate, calib, rate, status_rate

    # --- inputs -------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_head(self, msg: HeadAngles) -> None:
        t = self._now()
        alpha, beta, valid = cv.head_angles(msg)
        stale = self._gate.stale_poses
        if not self._gate.on_head(t, alpha, beta, valid, stamp_s(msg.header.stamp)):
            if self._gate.stale_poses != stale:
                self.get_logger().warning(
                    f'refused a head pose {t - stamp_s(msg.header.stamp):.3f} s old by its camera '
                    'stamp', throttle_duration_sec=2.0)
            self._publish(self._output(t))
            return
        self._stamp = msg.header.stamp
        result = self._calib.add(t, alpha, beta, valid, self._gate.heading(t))
        if result is not None:
            self._finish_calibration(result)
        self._publish(self._output(t))

    def _on_chair_state(self, msg: ChairState) -> None:
        held = [name for name, bit in _HOLDING_FAULTS if msg.fault_flags & bit]
        self._gate.on_stage_holding(self._now(), 'chair end', '+'.join(held) if held else None)

    def _on_control(self, msg: ControlStatus) -> None:
        """dynamic_node's status: its ``activation`` is the gate activation it follows (0: none)."""
        following = msg.activation == self._gate.activation and msg.state in (
            ControlStatus.STATE_ACTIVE, ControlStatus.STATE_STOPPING)
        self._gate.on_stage_holding(self._now(), 'dynamic_node', None if following else
                                    f'not following activation {self._gate.activation} '
                                    f'({msg.reason})')

    def _on_odom(self, msg: Odometry) -> None:
        self._gate.on_heading(self._now(), cv.yaw(msg.pose.pose.orientation))

    def _on_estop(self, msg: Bool) -> None:
        self._gate.set_estop(bool(msg.data))
        if msg.data and self._calib.active:
            self._finish_calibration(CalibrationResult(None, 'refused: emergency stop engaged'))
        self._publish(self._output())

    def _on_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        resp.success, resp.message = self._gate.enable(bool(req.data))
        self.get_logger().info(f'/headchair/enable {req.data}: {resp.message}')
        self._publish(self._output())
        return resp

    async def _on_calibrate(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        if self._calib_future is not None:
            resp.success, resp.message = False, 'refused: calibration already in progress'
            return resp
        if self._gate.enabled:
            resp.success = False
            resp.message = ('refused: enabled; a new neutral would change what the head commands '
                            'under a moving chair: call /headchair/enable false first')
            self.get_logger().warning(resp.message)
            return resp
        self._calib_future = Future()
        self._calib.start(self._now())
        self._gate.set_calibrating(True)
        self.get_logger().info('calibration started: hold the head still, looking straight')
        result: CalibrationResult = await self._calib_future
        resp.success, resp.message = result.success, result.reason
        return resp

    def _finish_calibration(self, result: CalibrationResult) -> None:
        if result.success and self._mount is CameraMount.WORLD and result.neutral is not None \
                and result.neutral.psi is None:
            result = CalibrationResult(None, 'refused: camera_mount=world needs a fresh /odom')
        self._gate.set_calibrating(False)
        if result.neutral is not None:
            self._gate.set_neutral(result.neutral)
            self.get_logger().info(result.reason)
        else:
            self.get_logger().warn(f'calibration {result.reason}')
        if self._calib_future is not None and not self._calib_future.done():
            self._calib_future.set_result(result)
        self._calib_future = None

    def _on_timer(self) -> None:
        t = self._now()
        result = self._calib.tick(t)
        if result is not None:
            self._finish_calibration(result)
        if t - self._last_pub >= 0.9 / self._rate:
            self._publish(self._output(t))

    # --- outputs ------------------------------------------------------------------------------
    def _output(self, t: Optional[float] = None) -> GateOutput:
        return self._gate.output(self._now() if t is None else t)

    def _publish(self, out: GateOutput) -> None:
        self._last_pub = self._now()
        self._pub_ref.publish(cv.twist(out.u_ref, out.omega_ref))
        self._pub_ref_st.publish(cv.twist_stamped(out.u_ref, out.omega_ref, self._stamp,
                                                  'base_link'))
        self._publish_status(out, False)

    def _publish_status(self, out: GateOutput, periodic: bool) -> None:
        key = (out.state, out.reason)
        changed = key != self._last_key
        if not (changed or periodic):
            return
        if changed:
            if out.state.name in ('STOPPING', 'ESTOP'):  # one call site per severity (rclpy)
                self.get_logger().warn(f'gate {out.state.name}: {out.reason}')
            else:
                self.get_logger().info(f'gate {out.state.name}: {out.reason}')
            self._last_key = key
        now = self.get_clock().now().to_msg()
        self._pub_status.publish(cv.control_status(now, out.state, out.reason, out.calibrated,
                                                   out.enabled, out.estop, self._stamp,
                                                   out.u_ref, out.omega_ref, out.active_since,
                                                   out.activation))
        self._beats += 1
        if not changed and self._beats % self._diag_every:
            return
        self._pub_diag.publish(cv.diagnostics(now, 'headchair_control: kinematic gate',
                                              self.get_name(), out.state, out.reason, {
                                                  'calibrated': str(out.calibrated),
                                                  'enabled': str(out.enabled),
                                                  'estop': str(out.estop),
                                                  'u_ref': f'{out.u_ref:.3f}',
                                                  'omega_ref': f'{out.omega_ref:.3f}'}))


def main(args=None) -> None:
    """Run kinematic_node until shutdown."""
    run_node('kinematic_node', KinematicNode, args, coroutines=True)   # async calibrate


if __name__ == '__main__':
    main()
