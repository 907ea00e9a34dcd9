"""gesture_node with the real gate (kinematic_node) on what vision publishes for a rendered user.

The user holds still (calibration), closes the eyes at neutral (arms), drives forward, then
closes the eyes with the head still pitched forward (disarms). Every frame is rendered, run
through the vision pipeline and published as vision_node publishes it (features and angles,
stamped now), at 30 Hz.
"""
from __future__ import annotations

import time

import cv2
import pytest
from headchair_msgs.msg import ControlStatus, FaceFeatures, HeadAngles
from rclpy.node import Node
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger

from headchair_common.qos import command_qos, latched_qos
from headchair_control.kinematic_node import KinematicNode
from headchair_panel.gesture_node import GestureNode
from headchair_vision.conversions import result_to_features, result_to_head_angles
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.sequences import Keyframe, render_sequence, sample

SCRIPT = [Keyframe(0.0, 0.0, 2.5, ramp_s=0.0),                    # still: calibration
          Keyframe(0.0, 0.0, 2.2, ramp_s=0.0, eyes_closed=True),  # gesture at neutral: arm
          Keyframe(0.0, 0.0, 1.0, ramp_s=0.0),                    # eyes open at neutral
          Keyframe(0.0, 15.0, 1.5),                               # pitch forward: drive
          Keyframe(0.0, 15.0, 2.2, ramp_s=0.0, eyes_closed=True),  # gesture while driving
          Keyframe(0.0, 15.0, 1.0, ramp_s=0.0)]


@pytest.fixture(scope='module')
def frames():
    """(ground truth, vision result) of every frame of SCRIPT."""
    cv2.setNumThreads(1)
    cfg = RenderConfig()
    proc = FrameProcessor()
    return [(fp, proc.process(img, fp.t, cfg.camera_matrix))
            for fp, img in render_sequence(cfg, sample(SCRIPT))]


def test_the_user_arms_and_disarms_with_the_eyes(spinner, frames) -> None:
    """Arms after calibration at neutral; the chair is at zero while the eyes are shut; disarms."""
    spinner.add(KinematicNode(context=spinner.context))
    spinner.add(GestureNode(context=spinner.context))
    rig = spinner.add(Node('gesture_rig', context=spinner.context))
    feat_pub = rig.create_publisher(FaceFeatures, 'headchair/features', command_qos())
    head_pub = rig.create_publisher(HeadAngles, 'headchair/head', command_qos())
    statuses, texts = [], []
    rig.create_subscription(ControlStatus, 'headchair/gate_status',
                            lambda m: statuses.append((time.monotonic(), m)), latched_qos())
    rig.create_subscription(String, 'headchair/gesture', lambda m: texts.append(m.data),
                            latched_qos())
    calibrate = rig.create_client(Trigger, 'headchair/calibrate')
    pending = None
    closed_at = []                                   # (monotonic time, eyes closed) per frame
    start = time.monotonic()
    for i, (fp, res) in enumerate(frames):
        while time.monotonic() < start + fp.t:
            spinner.executor.spin_once(timeout_sec=0.002)
        header = Header(frame_id='camera_optical_frame',
                        stamp=rig.get_clock().now().to_msg())
        feat_pub.publish(result_to_features(res, header))
        head_pub.publish(result_to_head_angles(res, header))
        closed_at.append((time.monotonic(), fp.pose.eyes_closed))
        if i == 15:
            pending = calibrate.call_async(Trigger.Request())
    spinner.spin_for(0.5)
    assert pending is not None and pending.done() and pending.result().success, \
        pending.result() if pending and pending.done() else 'calibration did not answer'

    def enabled_at(t: float) -> bool:
        before = [m for s, m in statuses if s <= t]
        return bool(before) and before[-1].enabled
    t_arm_gesture = next(mt for mt, c in closed_at if c)
    t_open = next(mt for mt, c in closed_at if not c and mt > t_arm_gesture)
    t_drive_gesture = next(mt for mt, c in closed_at if c and mt > t_open)
    assert not enabled_at(t_arm_gesture), 'enabled before the gesture'
    assert enabled_at(t_open + 0.3), f'the gesture at neutral did not arm: {texts}'
    assert 'arming…' in texts and 'armed' in texts
    driving = [m for s, m in statuses if t_open + 1.5 < s < t_drive_gesture]
    assert max(m.linear_velocity for m in driving) > 0.05, 'armed, the head did not drive'
    # while the eyes are shut the reference is zero (head timeout 0.2 s after the last pose)
    shut = [m for s, m in statuses if t_drive_gesture + 0.3 < s < t_drive_gesture + 1.5]
    assert shut and all(m.linear_velocity == 0.0 for m in shut), 'moved with the eyes shut'
    assert not enabled_at(closed_at[-1][0] + 0.4), f'the gesture did not disarm: {texts}'
    assert 'disarming…' in texts and texts[-1].startswith('disarmed')
