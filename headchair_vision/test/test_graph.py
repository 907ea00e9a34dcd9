"""Graph test: camera_node (rendered source) -> vision_node, β_p checked against ground truth."""
from __future__ import annotations

import math

import numpy as np
from headchair_msgs.msg import HeadAngles
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from headchair_common.qos import image_qos
from headchair_vision.camera_node import CameraNode
from headchair_common.stamps import stamp_to_seconds
from headchair_vision.core.render import RenderConfig, eyes_in_frame
from headchair_vision.core.sequences import sequence
from headchair_vision.vision_node import VisionNode

FPS = 60.0


def test_camera_to_vision_beta_p_matches_ground_truth(spinner, collector_factory,
                                                      vision_calibrator):
    """Every frame's stamp maps to a ground-truth pose; β_p is within 2° and absent w/o face.

    Nothing is valid before the calibrate press on the first neutral frames (the user protocol).
    """
    truth = sequence('face_loss', FPS)
    cam = spinner.add(CameraNode(context=spinner.context, parameter_overrides=[
        Parameter('source', value='render'), Parameter('sequence', value='face_loss'),
        Parameter('fps', value=FPS), Parameter('exit_at_end', value=True)]))
    spinner.add(VisionNode(context=spinner.context))
    calibration = vision_calibrator()
    probe = spinner.add(Node('graph_probe', context=spinner.context))
    images, poses = collector_factory(), collector_factory()
    probe.create_subscription(Image, '/camera/image_raw', images, image_qos())
    probe.create_subscription(HeadAngles, '/headchair/pose/homography', poses,
                              QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    assert spinner.spin_until(lambda: cam.done, 30.0)
    spinner.spin_until(lambda: len(poses) >= len(images), 2.0)
    assert calibration.calibrated, 'vision was not calibrated on the first neutral second'
    assert len(images) == len(truth)                   # reliable: every rendered frame arrived
    frame_of = {stamp_to_seconds(m.header.stamp): i for i, m in enumerate(images.msgs)}
    cfg = RenderConfig()
    errs, gone_valid = [], 0
    for msg in poses.msgs:
        fp = truth[frame_of[stamp_to_seconds(msg.header.stamp)]]
        if not eyes_in_frame(cfg, fp.pose):
            gone_valid += msg.beta_valid
        elif msg.beta_valid:
            errs.append(abs(math.degrees(msg.beta) - fp.pose.yaw_deg))
    assert gone_valid == 0
    assert len(poses) >= 0.5 * len(images)            # best-effort input may drop under load
    assert len(errs) >= 0.4 * len(poses)
    assert np.mean(errs) <= 1.0 and np.max(errs) <= 2.0
    assert max(abs(fp.pose.yaw_deg) for fp in truth) == 10.0
