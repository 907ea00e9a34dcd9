"""vision_node (real rclpy/DDS, in-process executor): a face entering the frame, at 10 fps.

Every face of the multi-face set is rendered on the curved 3D head, seen by every camera of the
set (320x240 and 640x480, 550-700 mm, cluttered, grey, skin-coloured and noisy backgrounds);
frames go through camera-topic messages exactly as camera_node sends them, one at a time at the
10 fps stamps of a webcam. Measured at the node's outputs: FaceFeatures (both eyes MEASURED,
within 0.064 eye distances of the true irises: 2 px at 320x240 and 600 mm, about 2° of yaw)
and /diagnostics (rejection counts of the plausibility verdict).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from headchair_common.qos import image_qos
from headchair_msgs.msg import EyeState, FaceFeatures, HeadAngles
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from headchair_common.stamps import stamp_to_seconds
from headchair_vision.conversions import bgr_to_image
from headchair_vision.core.faces import FACES
from headchair_vision.core.gt_cases import CAMERAS
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.sequences import Keyframe, sample
from headchair_vision.vision_node import VisionNode

RELIABLE10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
FPS = 10.0


def _header(t: float) -> Header:
    h = Header(frame_id='camera_optical_frame')
    h.stamp.sec, h.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    return h


TOLERANCE = 0.064      # eye distances: 2 px at 320x240, 600 mm

# Faces the node does not acquire on their irises yet (issue 10): (face, camera) -> measured.
NOT_YET = {
    ('messi', 0): 'first measured pair 6.2 px off the irises (bound 2.0 px)',
    ('messi', 1): 'first measured pair 4.8 px off the irises (bound 3.5 px)',
    ('messi', 3): 'first measured pair 12.0 px off the irises (bound 3.7 px)',
    ('messi_b', 0): 'first pair 6.2 px off the right iris label (was 15.6 px: on the brows)',
    ('messi_b', 1): 'glasses on a dark face at 640x480: no eye pair found',
    ('messi_b', 2): 'glasses on a dark face on the skin wall: no eye pair found',
    ('messi_b', 3): 'glasses on a dark face at 640x480: no eye pair found',
}


def _cases() -> list:
    out = []
    for face in FACES:
        for cam in range(len(CAMERAS)):
            reason = NOT_YET.get((face, cam))
            marks = () if reason is None else pytest.mark.xfail(strict=True, reason=reason)
            out.append(pytest.param(face, cam, marks=marks, id=f'{face}-cam{cam}'))
    return out


@pytest.mark.parametrize('face,camera', _cases())
def test_eyes_found_within_half_a_second_of_the_face_entering(spinner, collector_factory, face,
                                                              camera):
    """0.5 s of empty room, then a face: both eyes MEASURED on the true irises within 0.5 s.

    No face, eyes or valid pose is reported before it, and the rejection counters are on
    /diagnostics.
    """
    cam = RenderConfig(**CAMERAS[camera][1])
    scene = HeadScene(cam, face=face)
    script = [Keyframe(0.0, 0.0, 0.5, ramp_s=0.0, face_visible=False),
              Keyframe(0.0, 0.0, 1.0, ramp_s=0.0)]
    frames = [(fp, *render_head_with_truth(scene, fp.pose, fp.frame)) for fp in sample(script, FPS)]
    k = cam.camera_matrix
    spinner.add(VisionNode(context=spinner.context, parameter_overrides=[
        Parameter('focal_px', value=float(k[0, 0]))]))
    probe = spinner.add(Node('acq_probe', context=spinner.context))
    pub = probe.create_publisher(Image, '/camera/image_raw', image_qos())
    feats, poses, diags = collector_factory(), collector_factory(), collector_factory()
    probe.create_subscription(FaceFeatures, '/headchair/features', feats, RELIABLE10)
    probe.create_subscription(HeadAngles, '/headchair/pose/homography', poses, RELIABLE10)
    probe.create_subscription(DiagnosticArray, '/diagnostics', diags, 10)
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    t0 = 2000.0
    truth = {}
    for fp, img, tr in frames:
        truth[round(t0 + fp.t, 3)] = (fp, tr)
        n = len(feats)
        pub.publish(bgr_to_image(img, _header(t0 + fp.t)))
        assert spinner.spin_until(lambda: len(feats) > n, 5.0)
    enter = t0 + next(fp.t for fp, _, _ in frames if fp.pose.face_visible)
    first = None
    for msg in feats.msgs:
        t = round(stamp_to_seconds(msg.header.stamp), 3)
        fp, tr = truth[t]
        if not fp.pose.face_visible:
            assert not msg.face_found and msg.right_eye.state == EyeState.STATE_LOST
            continue
        both = (msg.right_eye.state, msg.left_eye.state) == (EyeState.STATE_MEASURED,) * 2
        if both and first is None:
            first = t
            seen = np.array([[msg.right_eye.x, msg.right_eye.y], [msg.left_eye.x, msg.left_eye.y]])
            bound = TOLERANCE * float(np.hypot(*(tr.iris_px[1] - tr.iris_px[0])))
            assert np.abs(seen - tr.iris_px).max() <= bound, (seen, tr.iris_px, bound)
    assert first is not None and first - enter <= 0.5 + 1e-6
    for msg in poses.msgs:
        if not truth[round(stamp_to_seconds(msg.header.stamp), 3)][0].pose.face_visible:
            assert not msg.beta_valid and math.isnan(msg.beta)

    def keys():
        return {v.key for d in diags.msgs for v in d.status[0].values}
    spinner.spin_until(lambda: 'rejected_flow_disagreement' in keys(), 3.0)
    assert {'rejected_eye_distance', 'rejected_turn_rate', 'rejected_flow_disagreement'} <= keys()
