"""camera_node and vision_node with real rclpy/DDS in an in-process executor."""
from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from headchair_msgs.msg import FaceFeatures, HeadAngles
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from headchair_common.qos import image_qos
from headchair_vision.camera_node import CameraNode
from headchair_common.stamps import stamp_to_seconds
from headchair_vision.conversions import bgr_to_image
from headchair_vision.core.errors import SourceError
from headchair_vision.vision_node import VisionNode

RELIABLE10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def params(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


def test_camera_node_rendered_source_publishes_frames_and_info(spinner, collector_factory):
    """source=render: bgr8 frames with increasing real stamps and matching CameraInfo."""
    cam = spinner.add(CameraNode(context=spinner.context, parameter_overrides=params(
        source='render', sequence='face_loss', fps=30.0, focal_px=300.0)))
    probe = spinner.add(cam.__class__.__mro__[1]('probe', context=spinner.context))
    images, infos = collector_factory(), collector_factory()
    probe.create_subscription(Image, '/camera/image_raw', images, image_qos())
    probe.create_subscription(CameraInfo, '/camera/camera_info', infos, image_qos())
    assert spinner.spin_until(lambda: len(images) >= 10 and len(infos) >= 10, 10.0)
    stamps = [stamp_to_seconds(m.header.stamp) for m in images.msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    m = images.msgs[0]
    assert (m.width, m.height, m.encoding, m.step) == (320, 240, 'bgr8', 960)
    assert infos.msgs[0].k[0] == 300.0 and infos.msgs[0].k[2] == 160.0
    assert infos.msgs[0].header.stamp == images.msgs[0].header.stamp


@pytest.mark.parametrize('noise', [2.0, 0.0])
def test_camera_node_render_has_sensor_noise(spinner, collector_factory, tmp_path, noise):
    """A still rendered head is never two bit-identical frames, as from a real camera.

    Fusion takes an absolute angle repeated bit-identically 10 times for a frozen source; the
    noise-free render (render_noise 0, kept for debugging) repeats every frame exactly.
    """
    pose = tmp_path / 'pose.txt'
    pose.write_text('0 0\n')
    cam = spinner.add(CameraNode(context=spinner.context, parameter_overrides=params(
        source=f'pose-file:{pose}', fps=30.0, render_noise=noise)))
    probe = spinner.add(cam.__class__.__mro__[1]('probe', context=spinner.context))
    images = collector_factory()
    probe.create_subscription(Image, '/camera/image_raw', images, image_qos())
    assert spinner.spin_until(lambda: len(images) >= 6, 10.0)
    frames = [np.frombuffer(m.data, np.uint8).astype(float) for m in images.msgs[:6]]
    diff = np.array([b - a for a, b in zip(frames, frames[1:])])
    if noise:
        assert all(np.any(d) for d in diff), 'two consecutive frames are bit-identical'
        assert abs(diff.std() - noise * np.sqrt(2.0)) <= 0.3 * noise   # rounding, clipping
    else:
        assert not np.any(diff)


def test_camera_node_missing_inputs_fail_at_start(spinner, tmp_path):
    """A missing device, file or folder is a SourceError when the node starts."""
    for src in ('/dev/video97', str(tmp_path / 'nope.avi'), str(tmp_path)):
        with pytest.raises(SourceError):
            CameraNode(context=spinner.context, parameter_overrides=params(source=src))
    bad = tmp_path / 'bad.avi'
    bad.write_bytes(b'not a video')
    with pytest.raises(SourceError, match='cannot decode'):
        CameraNode(context=spinner.context, parameter_overrides=params(source=str(bad)))


def test_camera_node_end_of_input_and_camera_info_yaml(spinner, collector_factory, tmp_path):
    """A short folder ends: exit_at_end sets done, /diagnostics says so; YAML intrinsics used."""
    import cv2
    for i in range(3):
        cv2.imwrite(str(tmp_path / f'{i:03d}.png'), np.full((48, 64, 3), 40 * i, np.uint8))
    (tmp_path / 'cam.yaml').write_text(
        'image_width: 640\nimage_height: 480\ncamera_name: c\n'
        'camera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 240, 0, 0, 1]}\n'
        'distortion_model: plumb_bob\n'
        'distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n')
    cam = spinner.add(CameraNode(context=spinner.context, parameter_overrides=params(
        source=str(tmp_path), exit_at_end=True, fps=30.0,
        camera_info_url=f'file://{tmp_path}/cam.yaml')))
    probe = spinner.add(cam.__class__.__mro__[1]('probe2', context=spinner.context))
    infos, diags = collector_factory(), collector_factory()
    probe.create_subscription(CameraInfo, '/camera/camera_info', infos, image_qos())
    probe.create_subscription(DiagnosticArray, '/diagnostics', diags, 10)
    assert spinner.spin_until(lambda: cam.done, 5.0)
    assert spinner.spin_until(
        lambda: any(d.status[0].message == 'end of input' for d in diags.msgs), 3.0)
    assert len(infos) == 3
    assert infos.msgs[0].k[0] == pytest.approx(500 * 64 / 640)      # scaled to the 64x48 images


class _Dying:
    """A live source that delivers two frames and then fails (unplugged webcam)."""

    live, fps = True, 30.0

    def __init__(self):
        self.n = 0

    def read(self):
        self.n += 1
        if self.n > 2:
            raise SourceError('camera /dev/videoX stopped delivering frames')
        return np.zeros((24, 32, 3), np.uint8)

    def close(self):
        pass


def test_camera_that_stops_is_reported_and_sends_nothing_stale(spinner, collector_factory,
                                                               monkeypatch):
    """After the source dies: an ERROR on /diagnostics and no further frames."""
    import headchair_vision.camera_node as cn
    monkeypatch.setattr(cn, 'open_source', lambda *a, **k: _Dying())
    cam = spinner.add(CameraNode(context=spinner.context,
                                 parameter_overrides=params(source='/dev/videoX')))
    probe = spinner.add(cam.__class__.__mro__[1]('probe3', context=spinner.context))
    images, diags = collector_factory(), collector_factory()
    probe.create_subscription(Image, '/camera/image_raw', images, image_qos())
    probe.create_subscription(DiagnosticArray, '/diagnostics', diags, 10)
    assert spinner.spin_until(lambda: any(d.status[0].level == DiagnosticStatus.ERROR
                                          for d in diags.msgs), 4.0)
    assert 'stopped delivering' in diags.msgs[-1].status[0].message
    n = len(images)
    spinner.spin_for(0.3)
    assert len(images) == n <= 2


def _vision(spinner, **kw):
    node = spinner.add(VisionNode(context=spinner.context,
                                  parameter_overrides=params(focal_px=300.0, **kw)))
    probe = spinner.add(node.__class__.__mro__[1]('vprobe', context=spinner.context))
    pub = probe.create_publisher(Image, '/camera/image_raw', image_qos())
    return node, probe, pub


def _header(t: float) -> Header:
    h = Header(frame_id='cam')
    h.stamp.sec, h.stamp.nanosec = int(t), int((t % 1) * 1e9)
    return h


def test_vision_node_estimates_and_keeps_stamps(spinner, collector_factory, renders):
    """Rendered frames in: FaceFeatures + valid β_p with the frame's stamp after calibration."""
    cfg, frames = renders.rendered('face_loss')
    node, probe, pub = _vision(spinner)
    feats, poses, flows = collector_factory(), collector_factory(), collector_factory()
    probe.create_subscription(FaceFeatures, '/headchair/features', feats, RELIABLE10)
    probe.create_subscription(HeadAngles, '/headchair/pose/homography', poses, RELIABLE10)
    probe.create_subscription(HeadAngles, '/headchair/pose/flow', flows, RELIABLE10)
    client = probe.create_client(Trigger, '/headchair/vision/calibrate')
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    sent = {}
    for fp, img in frames[:60]:
        t = 1000.0 + fp.t
        sent[round(t, 6)] = fp
        pub.publish(bgr_to_image(img, _header(t)))
        n = len(poses)
        spinner.spin_until(lambda: len(poses) > n, 1.0)
        if fp.frame == 14:                                      # the neutral, held since frame 0
            assert spinner.call(client, Trigger.Request()).success
    assert len(poses) >= 50
    for msg in poses.msgs:
        fp = sent[round(stamp_to_seconds(msg.header.stamp), 6)]
        assert msg.source == HeadAngles.SOURCE_HOMOGRAPHY
        assert msg.alpha_valid == msg.beta_valid       # the eye fit's absolute pitch rides along
        if not fp.pose.face_visible:
            assert not msg.beta_valid and math.isnan(msg.beta) and math.isnan(msg.alpha)
        elif msg.beta_valid:
            assert abs(math.degrees(msg.beta) - fp.pose.yaw_deg) < 2.0 and msg.beta_variance > 0
            assert abs(math.degrees(msg.alpha) - fp.pose.pitch_deg) < 2.0
    assert spinner.spin_until(lambda: len(flows) >= len(poses), 2.0)
    for msg in flows.msgs:                              # optical flow: same stamps, own source
        fp = sent[round(stamp_to_seconds(msg.header.stamp), 6)]
        assert msg.source == HeadAngles.SOURCE_OPTICAL_FLOW
        if not fp.pose.face_visible:
            assert not msg.beta_valid and math.isnan(msg.beta)
        elif msg.beta_valid:
            assert abs(math.degrees(msg.beta) - fp.pose.yaw_deg) < 2.0 and msg.beta_variance > 0
    assert not any(m.beta_valid for m in poses.msgs[:14])         # never self-calibrated
    assert sum(m.beta_valid for m in poses.msgs) >= 12          # calibrated at frame 14 of 30
    gone = [m for m in poses.msgs
            if not sent[round(stamp_to_seconds(m.header.stamp), 6)].pose.face_visible]
    assert len(gone) >= 20                                      # invalid, not skipped
    f = next(m for m in feats.msgs if m.face_found)
    assert f.localizer == FaceFeatures.LOCALIZER_SKIN and f.num_corners > 0
    assert f.left_eye.x > f.right_eye.x and f.left_eye.state == 1


@pytest.mark.parametrize('mutate, reason', [
    (lambda m: setattr(m, 'encoding', 'yuv422'), 'unsupported encoding'),
    (lambda m: setattr(m, 'step', 10), 'step'),
    (lambda m: setattr(m, 'data', bytes(m.data[:100])), 'truncated'),
    (lambda m: (setattr(m, 'width', 0), setattr(m, 'height', 0)), 'zero-size'),
])
def test_vision_node_rejects_bad_frames_and_keeps_running(spinner, collector_factory, frontal,
                                                          mutate, reason):
    """Bad image: invalid HeadAngles with its stamp, ERROR diagnostics; next good frame works."""
    cfg, img = frontal
    node, probe, pub = _vision(spinner)
    poses, diags, feats = collector_factory(), collector_factory(), collector_factory()
    probe.create_subscription(HeadAngles, '/headchair/pose/homography', poses, RELIABLE10)
    probe.create_subscription(DiagnosticArray, '/diagnostics', diags, 10)
    probe.create_subscription(FaceFeatures, '/headchair/features', feats, RELIABLE10)
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    bad = bgr_to_image(img, _header(5.0))
    mutate(bad)
    pub.publish(bad)
    assert spinner.spin_until(lambda: len(poses) >= 1, 3.0)
    assert not poses.msgs[0].beta_valid and math.isnan(poses.msgs[0].beta)
    assert stamp_to_seconds(poses.msgs[0].header.stamp) == 5.0
    assert spinner.spin_until(lambda: any(reason in d.status[0].message for d in diags.msgs), 3.0)
    pub.publish(bgr_to_image(img, _header(6.0)))
    assert spinner.spin_until(lambda: len(feats) >= 1, 3.0)
    assert feats.msgs[0].face_found


def test_vision_node_accepts_rgb8_and_mono8(spinner, collector_factory, frontal):
    """rgb8 and mono8 are decoded (a mono frame still runs; skin finds nothing or Haar does)."""
    cfg, img = frontal
    node, probe, pub = _vision(spinner)
    feats = collector_factory()
    probe.create_subscription(FaceFeatures, '/headchair/features', feats, RELIABLE10)
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    rgb = bgr_to_image(img[..., ::-1].copy(), _header(1.0))
    rgb.encoding = 'rgb8'
    pub.publish(rgb)
    assert spinner.spin_until(lambda: len(feats) >= 1, 3.0)
    assert feats.msgs[0].face_found and feats.msgs[0].localizer == FaceFeatures.LOCALIZER_SKIN
    mono = Image(header=_header(2.0), height=240, width=320, encoding='mono8', step=320,
                 data=img[..., 1].tobytes())
    pub.publish(mono)
    assert spinner.spin_until(lambda: len(feats) >= 2, 3.0)
    assert feats.msgs[1].localizer != FaceFeatures.LOCALIZER_SKIN     # no colour: no skin


def test_calibrate_service(spinner, collector_factory, renders):
    """The Trigger refuses without a face, succeeds on a frontal frame; debug image published."""
    cfg, frames = renders.rendered('face_loss')
    node, probe, pub = _vision(spinner, debug_image_rate=30.0)
    client = probe.create_client(Trigger, '/headchair/vision/calibrate')
    debug, feats = collector_factory(), collector_factory()
    probe.create_subscription(Image, '/headchair/debug_image', debug, 1)
    probe.create_subscription(FaceFeatures, '/headchair/features', feats, RELIABLE10)
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    resp = spinner.call(client, Trigger.Request())
    assert not resp.success and 'no frame' in resp.message
    empty = next(img for fp, img in frames if not fp.pose.face_visible)
    pub.publish(bgr_to_image(empty, _header(1.0)))
    assert spinner.spin_until(lambda: len(feats) >= 1, 3.0)
    resp = spinner.call(client, Trigger.Request())
    assert not resp.success and 'no face' in resp.message
    for i, (fp, img) in enumerate(frames[:4]):
        pub.publish(bgr_to_image(img, _header(2.0 + i)))
        spinner.spin_until(lambda: len(feats) >= 2 + i, 3.0)
    resp = spinner.call(client, Trigger.Request())
    assert resp.success, resp.message
    assert spinner.spin_until(lambda: len(debug) >= 1, 3.0)
    assert debug.msgs[-1].encoding == 'bgr8' and debug.msgs[-1].width == 320
