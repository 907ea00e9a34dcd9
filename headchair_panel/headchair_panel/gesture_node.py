"""gesture_node: the user arms and disarms the chair with the eyes, hands-free.

Feeds vision's features and the fused head pose to EyeClosureGesture; a completed gesture on a
disabled, calibrated gate with the head at neutral asks /headchair/enable true (arm); on an
enabled gate it asks false (disarm). The gate decides as for any other button. What the user's
helpers see is published as text on headchair/gesture (latched): 'arming…', 'armed', ...
"""
from __future__ import annotations

import math
from typing import Optional

from headchair_msgs.msg import ControlStatus, FaceFeatures, EyeState, HeadAngles
from rclpy.node import Node
from std_msgs.msg import String

from headchair_common.gate_buttons import GateButtons
from headchair_common.qos import command_qos, latched_qos
from headchair_common.params import descriptor
from headchair_common.process import run_node
from headchair_common.stamps import stamp_to_seconds
from headchair_control.parameters import declare
from headchair_panel.core.gesture import EyeClosureGesture, GestureParams

GESTURE = 'headchair/gesture'


def _seconds(msg) -> float:
    return stamp_to_seconds(msg.header.stamp)


class GestureNode(Node):
    """Thin wiring around EyeClosureGesture and the gate's enable button."""

    def __init__(self, **kwargs) -> None:
        super().__init__('gesture_node', **kwargs)
        p = GestureParams(
            hold_s=declare(self, 'hold_s', 1.5, 'the eyes stay closed this long, head still (s)',
                           0.5, 5.0),
            show_after_s=declare(self, 'show_after_s', 0.5, 'closure shown as arming…/'
                                 'disarming… from this long on (s); < hold_s', 0.0, 4.9),
            still_fraction=declare(self, 'still_fraction', 0.03, 'largest face-centre motion '
                                   'during the closure, fraction of the face size', 0.005, 0.5),
            neutral_tolerance=declare(self, 'neutral_tolerance', math.radians(6.0), 'arm only '
                                      'with |alpha|, |beta| of the last open-eye pose below this '
                                      '(rad)', 0.01, 0.5),
            pose_max_age_s=declare(self, 'pose_max_age_s', 0.6, 'that pose is at most this old '
                                   'when the eyes close (s)', 0.05, 5.0),
            reopen_s=declare(self, 'reopen_s', 0.5, 'eyes open this long before the next '
                             'gesture counts (s)', 0.0, 5.0),
            face_gap_s=declare(self, 'face_gap_s', 0.3, 'frames without a face tolerated inside '
                               'a closure (s)', 0.0, 1.0),
            far_frames=self.declare_parameter('far_frames', 3, descriptor(
                'frames in a row away from the still face centre that break a closure', 1, 30,
                integer=True)).value)
        self._det = EyeClosureGesture(p)
        self._buttons = GateButtons(self, self._on_answer)
        self._gate: Optional[ControlStatus] = None
        self._text = ''
        self._note = ''
        self._pub = self.create_publisher(String, GESTURE, latched_qos())
        self.create_subscription(FaceFeatures, 'headchair/features', self._on_features,
                                 command_qos())
        self.create_subscription(HeadAngles, 'headchair/head', self._on_head, command_qos())
        self.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                 latched_qos())
        self.create_timer(0.5, lambda: self._show(force=True))
        self._show(force=True)

    @property
    def armed(self) -> bool:
        """Whether the gate is enabled (the chair may follow the head)."""
        return self._gate is not None and bool(self._gate.enabled)

    def _on_gate(self, msg: ControlStatus) -> None:
        self._gate = msg
        self._show()

    def _on_head(self, msg: HeadAngles) -> None:
        self._det.on_head(_seconds(msg), msg.alpha, msg.beta, msg.alpha_valid and msg.beta_valid)

    def _on_features(self, msg: FaceFeatures) -> None:
        t = _seconds(msg)
        measured = EyeState.STATE_MEASURED in (msg.left_eye.state, msg.right_eye.state)
        size = max(msg.ellipse_l1, msg.ellipse_l2)
        neutral = self._det.on_features(t, msg.face_found, measured, msg.ellipse_cx,
                                        msg.ellipse_cy, size)
        if neutral is not None:
            self._completed(neutral)
        self._show(t)

    def _completed(self, neutral: bool) -> None:
        if self.armed:
            self.get_logger().info('gesture: disarm')
            self._buttons.enable(False)
        elif self._gate is None or not self._gate.calibrated:
            self._note = 'not armed: calibrate first'
            self.get_logger().warning('gesture made, but control is not calibrated')
        elif not neutral:
            self._note = 'not armed: look straight ahead to arm'
            self.get_logger().warning('gesture made away from neutral: not arming')
        else:
            self.get_logger().info('gesture: arm')
            self._buttons.enable(True)

    def _on_answer(self, action: str, ok: bool, message: str) -> None:
        self._note = '' if ok else f'{action} refused: {message}'
        if ok:   # rclpy wants one severity per call site
            self.get_logger().info(f'gesture {action}: {message}')
        else:
            self.get_logger().warning(f'gesture {action}: {message}')
        self._show(force=True)

    def _show(self, t: Optional[float] = None, force: bool = False) -> None:
        if t is not None and self._det.showing(t):
            text = 'disarming…' if self.armed else 'arming…'
            self._note = ''
        elif self.armed:
            text = 'armed'
        elif self._gate is None or not self._gate.calibrated:
            text = 'not calibrated'
        else:
            text = 'disarmed'
        if self._note and text in ('disarmed', 'not calibrated'):
            text = f'{text} ({self._note})'
        if text != self._text or force:
            self._text = text
            self._pub.publish(String(data=text))


def main(args=None) -> None:
    """Run gesture_node until shutdown."""
    run_node('gesture_node', GestureNode, args, startup_errors=(ValueError,))


if __name__ == '__main__':
    main()
