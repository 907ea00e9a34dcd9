"""vision_node: camera frames -> FaceFeatures, β_p and the optical-flow pose α_f, β_f, γ_f.

β_p goes to /headchair/pose/homography, the flow pose to /headchair/pose/flow.

Each image callback is: decode, one FrameProcessor call, one FlowProcessor call on the same
frame's result, publish. Every output carries the frame's stamp; a frame without face or eyes,
or one that cannot be decoded, yields invalid (NaN) HeadAngles, never the last good value.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from headchair_common.params import descriptor
from headchair_common.qos import command_qos, latched_qos, newest_image_qos
from headchair_common.stamps import stamp_to_seconds
from headchair_msgs.msg import ControlStatus, FaceFeatures, HeadAngles
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from .conversions import (bgr_to_image, camera_info_to_k, flow_to_head_angles, homography_angles,
                          image_to_bgr, result_to_features, result_to_head_angles)
from .core.debug import draw_debug
from .core.errors import FrameError
from .core.flow_pose import AxisAnchor
from .core.flow_processor import FlowProcessor, FlowProcessorConfig
from .core.flow_track import FlowTrackConfig
from .core.pipeline import FrameProcessor, ProcessorConfig
from .core.sources import Intrinsics
from .node_util import run


class VisionNode(Node):
    """Runs the paper's §2.1 pipeline on every received frame."""

    def __init__(self, **kwargs) -> None:
        super().__init__('vision_node', **kwargs)
        p = self.declare_parameter
        cfg = ProcessorConfig(
            localizer=p('localizer', 'auto', descriptor(
                "face localizer: 'auto' (skin, Haar cascade when the skin region is "
                "implausible), 'skin' (paper only) or 'haar'")).value,
            corner_threshold=p('corner_threshold', 100.0, descriptor(
                'min-eigenvalue corner threshold in the paper units (sum of squared grey-level '
                'gradients over 5x5); paper: 100', 1.0, 1e6)).value,
            min_correlation=p('min_correlation', 0.55, descriptor(
                'eye-template normalized correlation below this is no measurement',
                0.0, 1.0)).value,
            eye_distance_mm=p('eye_distance_mm', 63.0, descriptor(
                "user's inter-pupillary distance (mm); 63 = adult average", 40.0, 90.0)).value,
            pivot_behind_mm=p('pivot_behind_mm', 100.0, descriptor(
                'head rotation centre behind the eye plane (mm)', 0.0, 250.0)).value,
            auto_calibrate=p('auto_calibrate', True, descriptor(
                'take the first steady frontal frames as neutral pose if no calibrate call '
                'came')).value,
        )
        self._focal = p('focal_px', 0.0, descriptor(
            'focal length (px) used until a CameraInfo arrives; 0: 0.9375 * width', 0.0, 1e5)).value
        self._debug_hz = p('debug_image_rate', 0.0, descriptor(
            '/headchair/debug_image rate limit (Hz); 0 disables it', 0.0, 30.0)).value
        image_topic = p('image_topic', 'camera/image_raw', descriptor('input image topic')).value
        info_topic = p('camera_info_topic', 'camera/camera_info',
                       descriptor('input CameraInfo topic')).value
        self._processor = FrameProcessor(cfg)
        self._flow = FlowProcessor(self._flow_config(cfg))
        self._k: Optional[np.ndarray] = None
        self._frames = self._rejected = self._valid = self._flow_valid = 0
        self._last_error = ''
        self._last_debug = -math.inf
        self._features_pub = self.create_publisher(FaceFeatures, 'headchair/features',
                                                   command_qos())
        self._pose_pub = self.create_publisher(HeadAngles, 'headchair/pose/homography',
                                               command_qos())
        self._flow_pub = self.create_publisher(HeadAngles, 'headchair/pose/flow', command_qos())
        self._debug_pub = self.create_publisher(Image, 'headchair/debug_image', 1)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self.create_subscription(Image, image_topic, self._on_image, newest_image_qos())
        self.create_subscription(CameraInfo, info_topic, self._on_info, newest_image_qos())
        self._gate_enabled = False
        self.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                 latched_qos())
        self.create_service(Trigger, 'headchair/vision/calibrate', self._on_calibrate)
        self.create_timer(1.0, self._publish_diagnostics)

    def _flow_config(self, cfg: ProcessorConfig) -> FlowProcessorConfig:
        """Optical-flow parameters; head geometry shared with the β_p estimator."""
        p = self.declare_parameter
        fb = p('flow_fb_max_px', 0.5, descriptor(
            'optical flow: forward-backward error above which a point is rejected (px)',
            0.05, 5.0)).value
        gain = p('flow_reanchor_gain', 0.05, descriptor(
            'fraction of the beta_f - beta_p disagreement removed per trusted, still frame; '
            '0 = only the paper reset (beta_f := 0 when beta_p ~ 0)', 0.0, 1.0)).value
        absolute = p('flow_absolute_pitch', True, descriptor(
            'anchor alpha_f to the eye fit pitch (true) or keep it relative as the paper')).value
        anchor = AxisAnchor(gain=gain)
        base = FlowProcessorConfig.matching(cfg)
        pose = dataclasses.replace(base.pose, track=FlowTrackConfig(fb_max_px=fb))
        return dataclasses.replace(base, pose=pose, yaw_anchor=anchor,
                                   pitch_anchor=dataclasses.replace(anchor),
                                   absolute_pitch=absolute)

    def _on_info(self, msg: CameraInfo) -> None:
        k = camera_info_to_k(msg)
        if k is not None:
            self._k = k

    def _on_image(self, msg: Image) -> None:
        self._frames += 1
        try:
            frame = image_to_bgr(msg)
        except FrameError as exc:
            self._rejected += 1
            self._last_error = str(exc)
            self.get_logger().error(f'rejected frame: {exc}', throttle_duration_sec=2.0)
            self._pose_pub.publish(homography_angles(msg.header))
            self._flow_pub.publish(flow_to_head_angles(None, msg.header))
            return
        h, w = frame.shape[:2]
        k = self._k if self._k is not None else Intrinsics.from_focal(w, h, self._focal).k
        res = self._processor.process(frame, stamp_to_seconds(msg.header.stamp), k)
        self._valid += int(res.valid)
        self._features_pub.publish(result_to_features(res, msg.header))
        self._pose_pub.publish(result_to_head_angles(res, msg.header))
        flow = self._flow.process(self._processor.last_gray, res, k)
        self._flow_valid += int(flow.valid[1])
        self._flow_pub.publish(flow_to_head_angles(flow, msg.header))
        self._maybe_debug(frame, res, msg.header)

    def _maybe_debug(self, frame: np.ndarray, res, header: Header) -> None:
        if self._debug_hz <= 0:
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        if now - self._last_debug < 1.0 / self._debug_hz:
            return
        self._last_debug = now
        self._debug_pub.publish(bgr_to_image(draw_debug(frame, res), header))

    def _on_gate(self, msg: ControlStatus) -> None:
        self._gate_enabled = bool(msg.enabled)

    def _on_calibrate(self, request: Trigger.Request,
                      response: Trigger.Response) -> Trigger.Response:
        if self._gate_enabled:  # a new neutral would move beta's zero under a moving chair
            response.success = False
            response.message = ('refused: the chair is enabled (headchair/gate_status); disable '
                                'it with headchair/enable false first')
            self.get_logger().warning(response.message)
            return response
        try:
            cal = self._processor.calibrate_now()
        except FrameError as exc:
            response.success, response.message = False, f'not calibrated: {exc}'
            return response
        response.success = True
        response.message = (f'neutral eyes at ({cal.right_eye[0]:.1f}, {cal.right_eye[1]:.1f}) and '
                            f'({cal.left_eye[0]:.1f}, {cal.left_eye[1]:.1f}) px; '
                            'templates captured')
        self.get_logger().info(response.message)
        return response

    def _publish_diagnostics(self) -> None:
        st = DiagnosticStatus(name='headchair_vision: vision', hardware_id='vision')
        calibrated = self._processor.calibration is not None
        if self._frames == 0:
            st.level, st.message = DiagnosticStatus.WARN, 'no frames received'
        elif self._rejected and self._last_error:
            st.level, st.message = DiagnosticStatus.ERROR, f'rejecting frames: {self._last_error}'
        elif not calibrated:
            st.level, st.message = DiagnosticStatus.WARN, 'not calibrated: no beta_p yet'
        else:
            st.level, st.message = DiagnosticStatus.OK, 'tracking'
        st.values = [KeyValue(key='frames', value=str(self._frames)),
                     KeyValue(key='rejected', value=str(self._rejected)),
                     KeyValue(key='valid_beta_p', value=str(self._valid)),
                     KeyValue(key='valid_beta_f', value=str(self._flow_valid)),
                     KeyValue(key='calibrated', value=str(calibrated))]
        self._frames = self._rejected = self._valid = self._flow_valid = 0
        self._last_error = ''
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[st]))


def main(args=None) -> None:
    """Run vision_node until shutdown."""
    run('vision_node', VisionNode, args)


if __name__ == '__main__':
    main()
