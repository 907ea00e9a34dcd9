"""The safety gate's buttons, pressed the same way by every interface a person uses.

The helper's keys, the caregiver's panel and the user's arm gesture all calibrate, enable,
disable and stop the chair through the gate's own services and the latched E-stop topic; none of
them decides anything the gate would not. Calibration is two calls: vision first (re-anchors
the angles when vision offers it), then, once valid re-anchored angles have flowed for a moment
(vision's re-anchoring and a loaded machine can leave a gap, and control refuses to average a
neutral across one), control's neutral average.
"""
from __future__ import annotations

import time
from typing import Callable, Optional

from headchair_msgs.msg import HeadAngles
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from headchair_common.qos import command_qos, latched_qos

__all__ = ['GateButtons', 'VISION_CALIBRATE', 'CONTROL_CALIBRATE', 'ENABLE', 'ESTOP']

VISION_CALIBRATE = 'headchair/vision/calibrate'
CONTROL_CALIBRATE = 'headchair/calibrate'
ENABLE = 'headchair/enable'
ESTOP = 'headchair/estop'

# (action, accepted, message) once a press has an answer
Report = Callable[[str, bool, str], None]


class GateButtons:
    """One press at a time (a second one is refused while the first waits for its answer).

    The E-stop is not a service call and never waits: it is published at once, even while a
    calibration is in flight, and it is the one press that is never refused.
    """

    def __init__(self, node: Node, report: Report, settle_s: float = 0.3,
                 answer_timeout_s: float = 8.0, settle_timeout_s: float = 3.0) -> None:
        self._node = node
        self._report = report
        self._settle = settle_s
        self._vision = node.create_client(Trigger, VISION_CALIBRATE)
        self._calibrate = node.create_client(Trigger, CONTROL_CALIBRATE)
        self._enable = node.create_client(SetBool, ENABLE)
        self._estop = node.create_publisher(Bool, ESTOP, latched_qos())
        self._settle_timeout = settle_timeout_s
        self._valid_since: Optional[float] = None     # start of the current run of valid poses
        self._vision_done = 0.0
        node.create_subscription(HeadAngles, 'headchair/head', self._on_head, command_qos())
        self._timeout = answer_timeout_s     # longer than control's longest calibration (5 s)
        self._busy: Optional[str] = None
        self._busy_since = 0.0
        self._timer = None

    @property
    def busy(self) -> Optional[str]:
        """The press waiting for its answer; a gate that never answers frees it after a while."""
        if self._busy is not None and time.monotonic() - self._busy_since > self._timeout:
            self._report(self._busy, False, f'no answer in {self._timeout:.0f} s')
            self._busy = None
        return self._busy

    @busy.setter
    def busy(self, action: Optional[str]) -> None:
        self._busy, self._busy_since = action, time.monotonic()

    def estop(self, engaged: bool) -> None:
        """Engage (True) or release (False) the latched E-stop; released, the gate stays off."""
        self._estop.publish(Bool(data=bool(engaged)))
        self._report('estop' if engaged else 'release', True,
                     'E-stop engaged' if engaged else 'E-stop released; enable to resume')

    def enable(self, on: bool) -> bool:
        """Ask the gate for motion (True) or none (False); False if another press is pending."""
        return self._call('enable' if on else 'disable', self._enable, SetBool.Request(data=on))

    def calibrate(self) -> bool:
        """Vision calibration when offered, then control's; False if another press is pending."""
        if self.busy is not None:
            self._report('calibrate', False, f'busy: {self.busy} still waiting for its answer')
            return False
        if not self._vision.service_is_ready():
            return self._call('calibrate', self._calibrate, Trigger.Request())
        self.busy = 'calibrate'
        future = self._vision.call_async(Trigger.Request())
        future.add_done_callback(self._on_vision)
        return True

    def _on_head(self, msg: HeadAngles) -> None:
        if msg.alpha_valid and msg.beta_valid:
            if self._valid_since is None:
                self._valid_since = time.monotonic()
        else:
            self._valid_since = None

    def _on_vision(self, future: Future) -> None:
        ok, message = self._answer(future)
        if not ok:
            self.busy = None
            self._report('calibrate', False, f'vision: {message}')
            return
        self._vision_done = time.monotonic()
        self._valid_since = None
        self._timer = self._node.create_timer(0.05, self._calibrate_control)

    def _calibrate_control(self) -> None:
        now = time.monotonic()
        settled = self._valid_since is not None and now - self._valid_since >= self._settle
        if not settled and now - self._vision_done < self._settle_timeout:
            return                  # control would refuse: wait for valid re-anchored angles
        self._node.destroy_timer(self._timer)
        self._timer = None
        self.busy = None
        self._call('calibrate', self._calibrate, Trigger.Request())

    def _call(self, action: str, client, request) -> bool:
        if self.busy is not None:
            self._report(action, False, f'busy: {self.busy} still waiting for its answer')
            return False
        if not client.service_is_ready():
            self._report(action, False, f'{client.srv_name} is not offered (is control running?)')
            return False
        self.busy = action
        future = client.call_async(request)
        future.add_done_callback(lambda f: self._done(action, f))
        return True

    def _done(self, action: str, future: Future) -> None:
        self.busy = None
        ok, message = self._answer(future)
        self._report(action, ok, message)

    @staticmethod
    def _answer(future: Future) -> tuple:
        result = future.result() if future.exception() is None else None
        if result is None:
            return False, f'call failed: {future.exception()}'
        return bool(result.success), str(result.message)
