"""vision_node's calibration: uncalibrated start, latched topic, saved file, calibration turn."""
from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np
import pytest
from headchair_msgs.msg import HeadAngles, VisionCalibration
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from headchair_common.qos import image_qos
from headchair_common.stamps import stamp_to_seconds
from headchair_vision.conversions import bgr_to_image
from headchair_vision.core.calibration_msg import calibration_from_fields
from headchair_vision.core.gt_cases import OTHER_CAMERAS
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import ProcessorConfig
from headchair_vision.core.render import Pose, RenderConfig, render_frame, true_eye_pixels
from headchair_vision.core.sequences import Keyframe, sample
from headchair_vision.vision_node import VisionNode

RELIABLE10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A head 120 mm in front of its pivot with eyes 58 mm apart (ratio 2.07; assumed: 100 / 63 =
# 1.59): neutral, a calibration turn to 22 deg each way, then holds at +-20 and +-10 deg.
HEAD = RenderConfig(pivot_behind_mm=120.0, eye_distance_mm=58.0)
NEUTRAL_FRAMES = 18
TURN = [Keyframe(0.0, 0.0, 0.6, ramp_s=0.0), Keyframe(22.0, 0.0, 0.0, ramp_s=0.8),
        Keyframe(-22.0, 0.0, 0.0, ramp_s=1.6), Keyframe(0.0, 0.0, 0.3, ramp_s=0.8)]
HOLDS = [Keyframe(20.0, 0.0, 0.5), Keyframe(-20.0, 0.0, 0.5), Keyframe(10.0, 0.0, 0.5),
         Keyframe(-10.0, 0.0, 0.5)]


@functools.lru_cache(maxsize=1)
def _frames():
    return [(fp, render_frame(HEAD, fp.pose, fp.frame)) for fp in sample(TURN + HOLDS, 30.0)]


def _header(t: float) -> Header:
    h = Header(frame_id='camera_optical_frame')
    h.stamp.sec, h.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    return h


def _graph(spinner, collector_factory, **kw):
    node = spinner.add(VisionNode(context=spinner.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in {'focal_px': 300.0, **kw}.items()]))
    probe = spinner.add(node.__class__.__mro__[1]('calprobe', context=spinner.context))
    pub = probe.create_publisher(Image, '/camera/image_raw', image_qos())
    poses, cals = collector_factory(), collector_factory()
    probe.create_subscription(HeadAngles, '/headchair/pose/homography', poses, RELIABLE10)
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)

    def send(fp, img) -> None:
        n = len(poses)
        pub.publish(bgr_to_image(img, _header(100.0 + fp.t)))
        spinner.spin_until(lambda: len(poses) > n, 2.0)

    def latched():                        # a late subscriber: transient local delivers the last
        sub = probe.create_subscription(VisionCalibration, '/headchair/vision/calibration', cals,
                                        LATCHED)
        assert spinner.spin_until(lambda: len(cals) >= 1, 3.0)
        probe.destroy_subscription(sub)
        return cals.msgs.pop()
    return node, probe, poses, send, latched


def test_starts_uncalibrated_and_publishes_the_calibration_latched(spinner, collector_factory,
                                                                   tmp_path):
    """No β_p on a still frontal face until calibrate; then the latched topic holds the neutral.

    Saved to a file, it lets the next vision_node estimate from its first confirmed frame: a
    fresh track is reported once ``confirm_frames`` (2) frames in a row were plausible.
    """
    node, probe, poses, send, latched = _graph(spinner, collector_factory)
    assert not latched().calibrated
    for fp, img in _frames()[:NEUTRAL_FRAMES]:
        send(fp, img)
    assert len(poses) == NEUTRAL_FRAMES and not any(m.beta_valid for m in poses.msgs)
    resp = spinner.call(probe.create_client(Trigger, '/headchair/vision/calibrate'),
                        Trigger.Request())
    assert resp.success and '15 frame(s)' in resp.message, resp.message
    msg = latched()
    assert msg.calibrated and len(msg.neutral_stamps) == 15
    assert stamp_to_seconds(msg.header.stamp) == pytest.approx(100.0 + 17 / 30, abs=1e-6)
    assert msg.neutral_stamps[-1] == pytest.approx(100.0 + 17 / 30, abs=1e-6)
    truth = true_eye_pixels(HEAD, _frames()[0][0].pose)
    assert np.abs(np.array(msg.right_eye_px) - truth[0]).max() < 1.0
    assert np.abs(np.array(msg.left_eye_px) - truth[1]).max() < 1.0
    assert msg.geometry_source == 'assumed' and msg.pivot_distance == 0.1
    cal = calibration_from_fields(msg)
    cal.save(tmp_path / 'user.npz')
    spinner.remove(node)                  # a restart: the saved file is all the new node knows
    node2, _, poses2, send2, latched2 = _graph(spinner, collector_factory,
                                               calibration_file=str(tmp_path / 'user.npz'))
    assert latched2().calibrated
    confirm = ProcessorConfig().confirm_frames
    for fp, img in _frames()[:confirm]:
        send2(fp, img)
    assert [m.beta_valid for m in poses2.msgs] == [False] * (confirm - 1) + [True]
    assert abs(poses2.msgs[-1].beta) < math.radians(0.5)


def test_calibration_turn_measures_the_users_geometry(spinner, collector_factory):
    """calibrate_geometry during a turn: pivot / IPD within 10 % of the head's.

    The geometry is published latched, and the later ±20° and ±10° holds are within 3° (7° off
    with the assumed geometry).
    """
    node, probe, poses, send, latched = _graph(spinner, collector_factory)
    frames = _frames()
    for fp, img in frames[:NEUTRAL_FRAMES]:
        send(fp, img)
    assert spinner.call(probe.create_client(Trigger, '/headchair/vision/calibrate'),
                        Trigger.Request()).success
    geometry = probe.create_client(Trigger, '/headchair/vision/calibrate_geometry')
    assert spinner.spin_until(geometry.service_is_ready, 3.0)
    future = geometry.call_async(Trigger.Request())
    turn_end = len(sample(TURN, 30.0))
    i = NEUTRAL_FRAMES
    while not future.done() and i < turn_end:
        send(*frames[i])
        i += 1
    assert spinner.spin_until(future.done, 3.0)
    assert future.result().success, future.result().message
    msg = latched()
    assert msg.geometry_source == 'turn' and msg.geometry_frames >= 60
    assert msg.turn[0] > math.radians(15.0) and msg.turn[1] < -math.radians(15.0)
    ratio = msg.pivot_distance / msg.eye_distance
    assert abs(ratio / (120.0 / 58.0) - 1.0) < 0.10, ratio
    first_hold = len(poses)
    for fp, img in frames[i:]:
        send(fp, img)
    errors = [abs(math.degrees(m.beta) - fp.pose.yaw_deg)
              for m, (fp, _) in zip(poses.msgs[first_hold:], frames[i:])
              if fp.settled and fp.t > TURN[0].hold_s + 3.2 and m.beta_valid]
    assert len(errors) >= 20 and max(errors) <= 3.0, max(errors)


def test_a_calibrate_request_on_a_pair_narrower_than_the_face_lengthens_the_lever(
        spinner, collector_factory):
    """messi's tracked pair is its inner eye corners, 0.30 face widths apart (irises 0.43).

    The calibration then carries the 'face width' geometry, on the latched topic and in the
    service's answer, so a replay or the other host estimates with the same lever.
    """
    label, cam = OTHER_CAMERAS[0]
    cfg = RenderConfig(**cam)
    img, _ = render_head_with_truth(HeadScene(cfg, face='messi'), Pose())
    node, probe, poses, send, latched = _graph(spinner, collector_factory, focal_px=cfg.focal_px)
    for i in range(6):
        send(SimpleNamespace(t=0.1 * i), img)
    resp = spinner.call(probe.create_client(Trigger, '/headchair/vision/calibrate'),
                        Trigger.Request())
    assert resp.success and 'face width: the eye points' in resp.message, resp.message
    msg = latched()
    assert msg.calibrated and msg.geometry_source == 'face width'
    assert 0.12 < msg.pivot_distance < 0.15 and msg.eye_distance == pytest.approx(0.063)
