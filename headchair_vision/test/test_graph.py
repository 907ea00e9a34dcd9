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


def test_a_still_rendered_head_keeps_the_fused_pose_valid(spinner, collector_factory,
                                                          vision_calibrator, tmp_path):
    """camera -> vision -> fusion on a head held still for seconds: the fused pose stays valid.

    Fusion reads an absolute angle repeated bit-identically 10 times as a frozen source. A
    noise-free render of a still head can converge to exactly such a value (whether it does
    depends on the last bits of the trackers' history), so the demo's drive went invalid
    mid-turn in clean-clone runs and the chair stopped for the rest of it. camera_node's render
    now has a camera's sensor noise (``render_noise``, 2 grey levels; the frames themselves are
    checked in test_nodes).
    """
    from headchair_fusion.fusion_node import FusionNode

    pose = tmp_path / 'pose.txt'
    pose.write_text('0 0\n')
    spinner.add(CameraNode(context=spinner.context, parameter_overrides=[
        Parameter('source', value=f'pose-file:{pose}'), Parameter('fps', value=30.0)]))
    spinner.add(VisionNode(context=spinner.context))
    spinner.add(FusionNode(context=spinner.context))
    calibration = vision_calibrator()
    probe = spinner.add(Node('graph_probe', context=spinner.context))
    fused = collector_factory()
    probe.create_subscription(HeadAngles, '/headchair/head', fused,
                              QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    assert spinner.spin_until(lambda: calibration.calibrated, 15.0)
    tmp = tmp_path / 'pose.tmp'
    tmp.write_text('15 15\n')
    tmp.replace(pose)                                   # the demo's left turn: tilted, turned
    spinner.spin_until(lambda: False, 1.0)              # the head gets there
    n = len(fused)
    spinner.spin_until(lambda: False, 4.0)              # and holds still
    held = fused.msgs[n:]
    assert len(held) >= 0.5 * 4.0 * 30.0, f'only {len(held)} fused poses in 4 s'
    valid = np.mean([m.alpha_valid and m.beta_valid for m in held])
    assert valid >= 0.95, f'fused pose valid on {valid:.0%} of a 4 s still hold'
    beta = [math.degrees(m.beta) for m in held if m.beta_valid]
    assert abs(np.median(beta) - 15.0) <= 1.5
