"""``headchair_status``: the live status line of a run, its keys, and (opt-in) demo auto-enable.

StatusNode listens; with ``--keys`` it also reads the terminal, so a helper next to the chair
presses the gate's buttons: c calibrate, e enable, d disable, space or Esc E-stop, x release,
q quit the run. AutoEnableNode presses the safety gate's buttons for a demo input
(calibrate vision if it offers it and is not calibrated yet, calibrate control, enable) once
the head has been still; it never runs unless asked (``--auto-enable``), because with a webcam
or a real chair a person must decide when the chair may move. Vision's neutral is taken when
its eyes have stayed put for ``eye_still_window`` (there are no angles before it), control's
once the re-anchored angles have been still for ``settle_window``.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from typing import List, Optional, TextIO

from headchair_common.features import measured_eyes
from headchair_common.gate_buttons import (CONTROL_CALIBRATE, ENABLE, VISION_CALIBRATE,
                                           GateButtons)
from headchair_common.qos import latched_qos
from headchair_common.process import make_executor, ros_process, spin_until
import rclpy
from geometry_msgs.msg import Twist
from headchair_msgs.msg import ControlStatus, FaceFeatures, HeadAngles
from headchair_msgs.msg import VisionCalibration
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from .keys import TerminalKeys
from .sequencer import AutoEnableSequence, EyeStillness, StillnessDetector, Step
from .statusline import KEY_LEGEND, RateMeter, Snapshot, format_status, key_action

VISION_CALIBRATION = 'headchair/vision/calibration'


class StatusNode(Node):
    """Keeps a Snapshot of the graph and writes it as one line, 5 times a second."""

    def __init__(self, stream: TextIO = sys.stderr, keys: Optional[TerminalKeys] = None,
                 quit_pid: int = 0, **kwargs) -> None:
        super().__init__('headchair_status', **kwargs)
        self.declare_parameter('total_frames', 0, ParameterDescriptor(
            description='frames in a file input, for the progress bar (0: unknown, no bar)'))
        self.declare_parameter('period', 0.2, ParameterDescriptor(
            description='seconds between updates of the line on a terminal'))
        self.declare_parameter('log_period', 2.0, ParameterDescriptor(
            description='seconds between printed lines when the output is not a terminal'))
        self.snapshot = Snapshot(total_frames=int(self.get_parameter('total_frames').value))
        self._stream = stream
        self._tty = stream.isatty()
        self._log_period = float(self.get_parameter('log_period').value)
        self._last_log = 0.0
        self._rate = RateMeter(1.0)
        self._info_frames = 0
        self._feature_frames = 0
        self.create_subscription(CameraInfo, 'camera/camera_info', self._on_info, 10)
        self.create_subscription(FaceFeatures, 'headchair/features', self._on_features, 10)
        self.create_subscription(HeadAngles, 'headchair/head', self._on_head, 10)
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, 10)
        self.create_subscription(ControlStatus, 'headchair/control_status', self._on_status, 10)
        self.create_subscription(String, 'headchair/gesture', self._on_gesture, latched_qos())
        self.create_subscription(VisionCalibration, VISION_CALIBRATION, self._on_vision_calibration,
                                 latched_qos())
        self.create_timer(float(self.get_parameter('period').value), self._draw)
        self._keys = keys
        self._quit_pid = quit_pid
        self._note_until = 0.0
        if keys is not None:
            self.snapshot.keys = True
            self._buttons = GateButtons(self, self._on_answer)
            self.create_timer(0.02, self._on_keys)
            if self._tty:
                self._stream.write(KEY_LEGEND + '\n')

    def _on_keys(self) -> None:
        for key in self._keys.read():
            action = key_action(key)
            if action is None:
                continue
            self.get_logger().info(f'key {key!r}: {action}')
            if action in ('estop', 'release'):
                self._buttons.estop(action == 'estop')
            elif action == 'calibrate':
                self._note('calibrating: hold the head still, looking straight', 10.0)
                self._buttons.calibrate()
            elif action in ('enable', 'disable'):
                self._buttons.enable(action == 'enable')
            elif action == 'quit':
                self._note('quitting', 60.0)
                os.kill(self._quit_pid or os.getpid(),
                        signal.SIGTERM if self._quit_pid else signal.SIGINT)

    def _on_answer(self, action: str, ok: bool, message: str) -> None:
        self._note(f'{action}: {message}' if ok else f'{action} REFUSED: {message}')

    def _note(self, text: str, seconds: float = 8.0) -> None:
        self.snapshot.note = text
        self._note_until = time.monotonic() + seconds
        self._draw()

    def _on_gesture(self, msg: String) -> None:
        self.snapshot.gesture = msg.data

    def _on_info(self, _msg: CameraInfo) -> None:
        self._info_frames += 1
        self._rate.add(time.monotonic())

    def _on_vision_calibration(self, msg: VisionCalibration) -> None:
        self.snapshot.vision_calibrated = bool(msg.calibrated)

    def _on_features(self, msg: FaceFeatures) -> None:
        self._feature_frames += 1
        self.snapshot.eyes = measured_eyes(msg)
        if self._info_frames == 0:          # no camera_info: count the vision output
            self._rate.add(time.monotonic())

    def _on_head(self, msg: HeadAngles) -> None:
        self.snapshot.beta = msg.beta if msg.beta_valid else math.nan
        self.snapshot.alpha = msg.alpha if msg.alpha_valid else math.nan

    def _on_cmd(self, msg: Twist) -> None:
        self.snapshot.u, self.snapshot.w = msg.linear.x, msg.angular.z

    def _on_status(self, msg: ControlStatus) -> None:
        self.snapshot.state, self.snapshot.reason = msg.state, msg.reason

    def _draw(self) -> None:
        now = time.monotonic()
        if self.snapshot.note and now > self._note_until:
            self.snapshot.note = ''
        self.snapshot.fps = self._rate.rate(now)
        self.snapshot.frames = max(self._info_frames, self._feature_frames)
        if self._tty:
            width = max(40, os.get_terminal_size(self._stream.fileno()).columns - 1)
            self._stream.write('\r' + format_status(self.snapshot, width) + '\x1b[K')
        elif now - self._last_log >= self._log_period:
            self._last_log = now
            self._stream.write(format_status(self.snapshot, 200) + '\n')
        self._stream.flush()

    def finish(self) -> None:
        """End the line so the shell prompt starts on a fresh one."""
        if self._tty:
            self._stream.write('\n')
            self._stream.flush()


class AutoEnableNode(Node):
    """Drives an AutoEnableSequence from /headchair/head and the gate's services."""

    def __init__(self, **kwargs) -> None:
        super().__init__('headchair_autoenable', **kwargs)
        self.declare_parameter('eye_still_window', 0.25, ParameterDescriptor(
            description='seconds both eyes must stay put before the vision calibration',
            read_only=True))
        self.declare_parameter('still_window', 0.3, ParameterDescriptor(
            description='seconds the head must be still before the control calibration when '
                        "vision needs none (control's own calibration takes 0.6 s in the "
                        'demo, 1 s by default)',
            read_only=True))
        self.declare_parameter('settle_window', 0.0, ParameterDescriptor(
            description='seconds of stillness after the vision calibration before the control '
                        "one; 0: start it on the first valid re-anchored pose (control's own "
                        'calibration refuses a head that moves while it averages)',
            read_only=True))
        self.declare_parameter('still_tolerance_deg', 1.5, ParameterDescriptor(
            description='largest α or β range (deg) over the window that counts as still',
            read_only=True))
        self.declare_parameter('calibrate_vision', True, ParameterDescriptor(
            description=f'call {VISION_CALIBRATE} first when vision offers it', read_only=True))
        self.declare_parameter('max_attempts', 3, ParameterDescriptor(
            description='refusals tolerated before giving up', read_only=True))
        self.still = StillnessDetector(float(self.get_parameter('still_window').value),
                                       math.radians(float(
                                           self.get_parameter('still_tolerance_deg').value)))
        self.sequence = AutoEnableSequence(bool(self.get_parameter('calibrate_vision').value),
                                           int(self.get_parameter('max_attempts').value))
        self._vision = self.create_client(Trigger, VISION_CALIBRATE)
        self._calibrate = self.create_client(Trigger, CONTROL_CALIBRATE)
        self._enable = self.create_client(SetBool, ENABLE)
        self._settle = float(self.get_parameter('settle_window').value)
        self.eyes = EyeStillness(float(self.get_parameter('eye_still_window').value))
        self.vision_calibrated = False
        self.create_subscription(FaceFeatures, 'headchair/features', self._on_features, 10)
        self.create_subscription(VisionCalibration, VISION_CALIBRATION, self._on_calibration,
                                 latched_qos())
        self._window: Optional[float] = None      # None: the detector's still_window
        self._in_flight: Optional[Future] = None
        self.create_subscription(HeadAngles, 'headchair/head', self._on_head, 10)
        self.create_timer(0.05, self._tick)

    def _on_head(self, msg: HeadAngles) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.still.add(t, msg.alpha, msg.beta, msg.alpha_valid and msg.beta_valid)

    def _on_features(self, msg: FaceFeatures) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.eyes.add(t, (msg.right_eye.x, msg.right_eye.y), (msg.left_eye.x, msg.left_eye.y),
                      measured_eyes(msg) == 2)

    def _on_calibration(self, msg: VisionCalibration) -> None:
        self.vision_calibrated = bool(msg.calibrated)

    def _tick(self) -> None:
        seq = self.sequence
        if self._in_flight is not None or seq.step in (Step.DONE, Step.FAILED):
            return
        if seq.step is Step.WAIT_STILL and seq.next_step is Step.VISION_CALIBRATE:
            if self.vision_calibrated and self._vision.service_is_ready():
                self.get_logger().info('vision is calibrated already (a saved or recorded '
                                       'calibration): calibrating control only')
                seq.skip_vision()
                return
            if not self.eyes.still():
                return
            seq.on_still()
        elif seq.step is Step.WAIT_STILL:
            if not self.still.still(self._window) or \
                    not seq.accept(self.still.pose(), self.still.tolerance * 2):
                return
            seq.on_still()
        if seq.step is Step.VISION_CALIBRATE and not self._vision.service_is_ready():
            self.get_logger().info(f'{VISION_CALIBRATE} not offered: calibrating control only')
            seq.skip_vision()
            return
        client, request = {
            Step.VISION_CALIBRATE: (self._vision, Trigger.Request()),
            Step.CONTROL_CALIBRATE: (self._calibrate, Trigger.Request()),
            Step.ENABLE: (self._enable, SetBool.Request(data=True)),
        }[seq.step]
        if not client.service_is_ready():
            return                       # the control node is not up yet: try next tick
        self.get_logger().info(f'auto-enable: {seq.step.value} ({client.srv_name})')
        self._in_flight = client.call_async(request)
        self._in_flight.add_done_callback(self._on_done)

    def _on_done(self, future: Future) -> None:
        self._in_flight = None
        step = self.sequence.step
        result = future.result()
        ok, message = (bool(result.success), result.message) if result is not None \
            else (False, f'call failed: {future.exception()}')
        nxt = self.sequence.on_result(ok, message)
        if step is Step.VISION_CALIBRATE and ok:
            self.still.reset()           # the neutral pose was redefined: wait again, briefly
            self._window = self._settle
        text = f'{": " + message if message else ""}; next: {nxt.value}'
        if ok:
            self.get_logger().info(f'auto-enable: {step.value} done{text}')
        else:   # rclpy wants one severity per call site
            self.get_logger().warning(f'auto-enable: {step.value} refused{text}')
        self._tick()                     # the next call need not wait for the timer


def wait_ready(wants: List[str], timeout: float) -> int:
    """Exit status 0 once each TOPIC:N has N subscribers (the graph listens), else 1."""
    goals = {t: int(n) for t, n in (w.rsplit(':', 1) for w in wants)}
    node = Node('headchair_wait_ready')
    short: dict = dict(goals)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            short = {t: node.count_subscribers(t) for t, n in goals.items()
                     if node.count_subscribers(t) < n}
            if not short:
                return 0
            time.sleep(0.05)
        print(f'headchair_status: graph not ready after {timeout:.0f} s: subscribers '
              f'{short} of {goals}', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()


def _overrides(argv: List[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='headchair_status',
        description='Live one-line status of a headchair run (fps, β, α, u, ω, gate state) and, '
                    'with --auto-enable, the demo sequence: wait for a still head, call '
                    f'{VISION_CALIBRATE} (if offered), {CONTROL_CALIBRATE}, {ENABLE} true. '
                    'Never use --auto-enable with a person in a real chair.')
    parser.add_argument('--auto-enable', action='store_true', help='calibrate and enable')
    parser.add_argument('--keys', action='store_true',
                        help='read keys from the terminal: ' + KEY_LEGEND.removeprefix('keys: '))
    parser.add_argument('--quit-pid', type=int, default=0,
                        help='with --keys: q sends SIGTERM to this process (the run) instead of '
                             'ending only the status line')
    parser.add_argument('--total-frames', type=int, default=0,
                        help='frames of a file input: shows a progress bar')
    parser.add_argument('--wait-for', nargs='+', metavar='TOPIC:N',
                        help='instead: exit 0 once every TOPIC has N subscribers (exit 1 after '
                             '--timeout), e.g. to start a camera only when the graph listens')
    parser.add_argument('--timeout', type=float, default=60.0, help='for --wait-for (s)')
    return parser.parse_args(argv)


def main(args: Optional[List[str]] = None) -> None:
    """Entry point of ``headchair_status``."""
    argv = sys.argv if args is None else args
    ns = _overrides(rclpy.utilities.remove_ros_args(argv)[1:])
    with ros_process(argv):
        if ns.wait_for:
            try:
                raise SystemExit(wait_ready(ns.wait_for, ns.timeout))
            except KeyboardInterrupt:
                raise SystemExit(130) from None
        executor = make_executor()
        nodes: List[Node] = []
        status: Optional[StatusNode] = None
        keys: Optional[TerminalKeys] = None
        try:
            if ns.keys:
                try:
                    keys = TerminalKeys()
                except OSError as exc:
                    print(f'headchair_status: no keys ({exc})', file=sys.stderr)
            status = StatusNode(keys=keys, quit_pid=ns.quit_pid, parameter_overrides=[
                Parameter('total_frames', value=ns.total_frames)])
            nodes.append(status)
            if ns.auto_enable:
                nodes.append(AutoEnableNode())
            for node in nodes:
                executor.add_node(node)
            spin_until(executor)
        finally:
            if keys is not None:
                keys.close()
            if status is not None:
                status.finish()
            executor.shutdown(timeout_sec=1.0)
            for node in nodes:
                node.destroy_node()


if __name__ == '__main__':
    main()
