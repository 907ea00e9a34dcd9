"""Graph test: camera_node (rendered driving script) -> vision_node -> fusion_node vs truth."""
from __future__ import annotations

import math

import numpy as np
from headchair_msgs.msg import HeadAngles
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from headchair_common.stamps import stamp_to_seconds
from headchair_fusion.fusion_node import FusionNode
from headchair_common.qos import image_qos
from headchair_vision.camera_node import CameraNode
from headchair_vision.core.sequences import sequence
from headchair_vision.vision_node import VisionNode

FPS = 60.0   # the driving script sampled at 60 Hz plays in 8.5 s; vision_node takes what it can
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def test_driving_script_beta_and_alpha_through_the_graph(spinner, collector_factory,
                                                         vision_calibrator):
    """Fused beta within 2 deg (MAE <= 1), alpha sign right, invalid while the face is gone."""
    truth = sequence('driving', FPS)
    cam = spinner.add(CameraNode(context=spinner.context, parameter_overrides=[
        Parameter('source', value='render'), Parameter('sequence', value='driving'),
        Parameter('fps', value=FPS), Parameter('exit_at_end', value=True)]))
    spinner.add(VisionNode(context=spinner.context))
    calibration = vision_calibrator()
    spinner.add(FusionNode(context=spinner.context))
    probe = spinner.add(Node('fusion_graph_probe', context=spinner.context))
    images, head, flow = collector_factory(), collector_factory(), collector_factory()
    probe.create_subscription(Image, '/camera/image_raw', images, image_qos())
    probe.create_subscription(HeadAngles, '/headchair/head', head, RELIABLE)
    probe.create_subscription(HeadAngles, '/headchair/pose/flow', flow, RELIABLE)
    assert spinner.spin_until(lambda: cam.done, 40.0)
    spinner.spin_for(0.5)
    assert calibration.calibrated, 'vision was not calibrated on the neutral start'
    assert len(images) == len(truth)
    frame_of = {stamp_to_seconds(m.header.stamp): i for i, m in enumerate(images.msgs)}
    assert all(m.source == HeadAngles.SOURCE_OPTICAL_FLOW for m in flow.msgs)
    beta_err, alpha_ok, alpha_n, gone_valid = [], 0, 0, 0
    for msg in head.msgs:
        assert msg.source == HeadAngles.SOURCE_FUSED
        i = frame_of.get(stamp_to_seconds(msg.header.stamp))
        if i is None:
            assert not msg.beta_valid  # only the timeout's invalid message has a non-frame stamp
            continue
        fp = truth[i]
        if not fp.pose.face_visible:
            gone_t = min(t.t for t in truth if not t.pose.face_visible)
            gone_valid += msg.beta_valid and fp.t - gone_t > 0.3
            continue
        if msg.beta_valid:
            beta_err.append(abs(math.degrees(msg.beta) - fp.pose.yaw_deg))
        if msg.alpha_valid and abs(fp.pose.pitch_deg) >= 5.0:
            alpha_n += 1
            alpha_ok += math.copysign(1, msg.alpha) == math.copysign(1, fp.pose.pitch_deg)
    assert gone_valid == 0
    assert len(beta_err) >= 0.3 * len(truth)
    assert np.mean(beta_err) <= 1.0 and np.max(beta_err) <= 2.0
    assert alpha_n > 50 and alpha_ok / alpha_n >= 0.99
