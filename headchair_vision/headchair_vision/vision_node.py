"""vision_node: camera frames -> FaceFeatures, β_p and the optical-flow pose α_f, β_f, γ_f.

β_p goes to /headchair/pose/homography, the flow pose to /headchair/pose/flow.

It starts uncalibrated (no β_p) unless given a saved calibration: the neutral is taken only on
request (headchair/vision/calibrate), never from whatever pose it first sees, and the per-user
geometry by a calibration turn (headchair/vision/calibrate_geometry). The calibration in use is
published latched on headchair/vision/calibration, so a recorder gets it.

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
from headchair_msgs.msg import ControlStatus, FaceFeatures, HeadAngles, VisionCalibration
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from .conversions import (bgr_to_image, camera_info_to_k, flow_to_head_angles, homography_angles,
                          image_to_bgr, result_to_features, result_to_head_angles)
from .compressed import compressed_to_bgr
from .core.calibration import Calibration
from .core.calibration_msg import fill_calibration_msg
from .core.debug import draw_debug
from .core.errors import FrameError
from .core.flow_pose import AxisAnchor
from .core.flow_processor import FlowProcessor, FlowProcessorConfig
from .core.flow_track import FlowTrackConfig
from .core.geometry import TurnCollector, fit_geometry_or_why
from .core.pipeline import FrameProcessor, ProcessorConfig
from .core.plausibility import REASONS
from .core.render import frontal_frame
from .core.sources import Intrinsics
from .core.tracking import EyeStatus
from .node_util import run
from .plausibility_params import plausibility_config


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
            auto_calibrate=False,
            eye_localizer=p('eye_localizer', 'template', descriptor(
                "eye localizer: 'template' (paper: corners, K-means, eye-template correlation) or "
                "'landmarks' (68-point dlib shape predictor)")).value,
            eye_position=p('eye_position', 'measured', descriptor(
                "eye position beta_p uses: 'measured' (the template match when the eye was "
                "measured; the Kalman filter gates, searches and bridges a miss) or 'filtered' "
                '(the Kalman state, as the paper)')).value,
            eye_point=p('eye_point', 'template', descriptor(
                "eye point beta_p is fitted to: 'template' (the centre of each eye-template "
                "match) or 'iris' (the darkness-weighted iris centre inside it: follows the "
                'eyeball, so the calibration turn fits the pivot better, but it needs irises the '
                'camera resolves; headchair_estimate chooses per input, docs/vision-eyes.md)'
                )).value,
            eye_shape=p('eye_shape', 'auto', descriptor(
                "how the eye templates are foreshortened as the head turns: 'flat' (both eyes "
                "cos beta), 'curved' (eye_surface_angle_deg) or 'auto' (flat until the turns "
                'show which correlates better, docs/accuracy.md)')).value,
            eye_surface_angle_deg=p('eye_surface_angle_deg', 45.0, descriptor(
                'sideways angle (deg) of the skin around an eye on a curved head: its templates '
                'are scaled by cos(angle -+ beta) / cos(angle)', 1.0, 80.0)).value,
            landmark_model=p('landmark_model', '', descriptor(
                "dlib 68-point shape predictor .dat; '' = Debian libdlib-data's file")).value,
            plausibility=plausibility_config(p),
        )
        calibration_file = p('calibration_file', '', descriptor(
            'saved calibration (.npz, headchair_estimate --save-calibration) to start with; '
            'empty: start uncalibrated until headchair/vision/calibrate')).value
        self._turn_target = p('geometry_turn_deg', 15.0, descriptor(
            'calibration turn: yaw (deg) to reach each way before the geometry is fitted',
            11.0, 45.0)).value
        self._turn_timeout = p('geometry_turn_timeout', 10.0, descriptor(
            'calibration turn: give up after this many seconds (s)', 1.0, 60.0)).value
        self._focal = p('focal_px', 0.0, descriptor(
            'focal length (px) used until a CameraInfo arrives; 0: 0.9375 * width', 0.0, 1e5)).value
        self._debug_hz = p('debug_image_rate', 0.0, descriptor(
            '/headchair/debug_image rate limit (Hz); 0 disables it', 0.0, 30.0)).value
        image_topic = p('image_topic', 'camera/image_raw', descriptor('input image topic')).value
        compressed = p('compressed_input', False, descriptor(
            'take sensor_msgs/CompressedImage on <image_topic>/compressed (a camera on another '
            'computer) instead of raw Image on image_topic')).value
        info_topic = p('camera_info_topic', 'camera/camera_info',
                       descriptor('input CameraInfo topic')).value
        self._processor = FrameProcessor(cfg)
        self._flow = FlowProcessor(self._flow_config(cfg))
        self._warm_up(cfg)
        self._turn: Optional[TurnCollector] = None
        self._turn_future: Optional[Future] = None
        self._turn_deadline = 0.0
        self._calibration_pub = self.create_publisher(
            VisionCalibration, 'headchair/vision/calibration', latched_qos())
        if calibration_file:
            self._processor.apply_calibration(Calibration.load(calibration_file))
            self._share_geometry()
            self.get_logger().info(f'calibration from {calibration_file}: '
                                   f'{self._processor.calibration.describe()}; '
                                   f'{self._processor.geometry.describe()}')
        self._publish_calibration()
        self._k: Optional[np.ndarray] = None
        self._frames = self._rejected = self._valid = self._flow_valid = 0
        self._slide_armed: Optional[bool] = None     # head_slide check: None while learning
        self._last_error = ''
        self._last_debug = -math.inf
        self._features_pub = self.create_publisher(FaceFeatures, 'headchair/features',
                                                   command_qos())
        self._pose_pub = self.create_publisher(HeadAngles, 'headchair/pose/homography',
                                               command_qos())
        self._flow_pub = self.create_publisher(HeadAngles, 'headchair/pose/flow', command_qos())
        self._debug_pub = self.create_publisher(Image, 'headchair/debug_image', 1)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self._decode = compressed_to_bgr if compressed else image_to_bgr
        self.create_subscription(CompressedImage if compressed else Image,
                                 image_topic + '/compressed' if compressed else image_topic,
                                 self._on_image, newest_image_qos())
        self.create_subscription(CameraInfo, info_topic, self._on_info, newest_image_qos())
        self._gate_enabled = False
        self.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                 latched_qos())
        self.create_service(Trigger, 'headchair/vision/calibrate', self._on_calibrate)
        self.create_service(Trigger, 'headchair/vision/calibrate_geometry',
                            self._on_calibrate_geometry,  # awaits image callbacks: own group
                            callback_group=MutuallyExclusiveCallbackGroup())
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

    def _warm_up(self, cfg: ProcessorConfig) -> None:
        """Run one throw-away frame now, before any camera frame arrives.

        The user's first frame then does not pay for loading the cascades and building the
        default templates (seconds on a busy machine).
        """
        frame = frontal_frame()
        h, w = frame.shape[:2]
        k = Intrinsics.from_focal(w, h, self._focal).k
        spare = FrameProcessor(cfg)
        res = spare.process(frame, 0.0, k)
        FlowProcessor(self._flow.config).process(spare.last_gray, res, k)

    def _on_info(self, msg: CameraInfo) -> None:
        k = camera_info_to_k(msg)
        if k is not None:
            self._k = k

    def _on_image(self, msg: Image) -> None:
        self._frames += 1
        try:
            frame = self._decode(msg)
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
        flow = self._flow.process(self._processor.last_gray, res, k)
        flow = self._flow.cross_checked(flow, res, self._processor.check_flow)
        if res.implausible:
            self.get_logger().warn(f'implausible estimate rejected: {", ".join(res.implausible)}',
                                   throttle_duration_sec=2.0)
        self._log_slide_check()
        self._valid += int(res.valid)
        self._features_pub.publish(result_to_features(res, msg.header))
        self._pose_pub.publish(result_to_head_angles(res, msg.header))
        self._flow_valid += int(flow.valid[1])
        self._flow_pub.publish(flow_to_head_angles(flow, msg.header))
        self._maybe_debug(frame, res, msg.header)
        if self._turn is not None:
            self._collect_turn(res, k)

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
        self._share_geometry()             # 'face width' for a pair narrower than the face
        response.success = True
        response.message = (f'{cal.describe()}; templates captured; '
                            f'{self._processor.geometry.describe()}')
        self.get_logger().info(response.message)
        self._publish_calibration()
        return response

    async def _on_calibrate_geometry(self, request: Trigger.Request,
                                     response: Trigger.Response) -> Trigger.Response:
        """Collect a turn left and right, fit pivot / IPD, answer when done or timed out."""
        if self._gate_enabled:  # a new head geometry would change beta under a moving chair
            response.success = False
            response.message = ('refused: the chair is enabled (headchair/gate_status); disable '
                                'it with headchair/enable false first')
            return response
        if self._processor.calibration is None:
            response.success, response.message = False, 'refused: calibrate the neutral first'
            return response
        if self._turn_future is not None:
            response.success, response.message = False, 'refused: a calibration turn is running'
            return response
        self._turn = TurnCollector(self._turn_target)
        self._turn_future = Future()
        self._turn_deadline = self._now() + self._turn_timeout
        self.get_logger().info(f'calibration turn: turn the head {self._turn_target:.0f} deg '
                               'left and right, then back')
        response.success, response.message = await self._turn_future
        return response

    def _collect_turn(self, res, k: np.ndarray) -> None:
        turn = self._turn
        if res.valid and res.right_status == res.left_status == EyeStatus.MEASURED:
            turn.add(*res.yaw_points, res.beta_p)       # the points β_p uses (eye_point)
        if not turn.complete and self._now() < self._turn_deadline:
            return
        g0 = self._processor.geometry
        right, left = turn.arrays()
        fitted, why = fit_geometry_or_why(right, left, k, self._processor.neutral_points,
                                          g0.eye_distance_mm)
        if fitted is None:
            self._finish_turn(False, f'geometry not calibrated from the turn ({len(right)} '
                                     f'frames with both eyes measured): {why}')
            return
        self._processor.set_geometry(fitted)
        self._share_geometry()
        self._publish_calibration()
        self._finish_turn(True, fitted.describe())

    def _share_geometry(self) -> None:
        """The optical flow turns about the pivot β_p uses: the processor's geometry, now."""
        g = self._processor.geometry
        self._flow.set_geometry(g.eye_distance_mm, g.pivot_behind_mm)

    def _finish_turn(self, ok: bool, message: str) -> None:
        if ok:
            self.get_logger().info(message)
        else:   # rclpy wants one severity per call site
            self.get_logger().warning(message)
        if self._turn_future is not None and not self._turn_future.done():
            self._turn_future.set_result((ok, message))
        self._turn, self._turn_future = None, None

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _publish_calibration(self) -> None:
        cal = self._processor.calibration
        header = Header(frame_id='camera_optical_frame', stamp=self.get_clock().now().to_msg())
        if cal is not None and cal.stamps and math.isfinite(cal.stamps[-1]):
            sec = int(math.floor(cal.stamps[-1]))
            header.stamp.sec, header.stamp.nanosec = sec, int((cal.stamps[-1] - sec) * 1e9)
        self._calibration_pub.publish(fill_calibration_msg(VisionCalibration(header=header), cal,
                                                           self._processor.geometry))

    def _log_slide_check(self) -> None:
        """Say once when the first turns after a calibration armed the head_slide check, or not.

        Not armed, a sideways lean of the whole body reads as a turn: the helper should know.
        """
        armed = self._processor.plausibility.slide_armed
        if armed is self._slide_armed:
            return
        self._slide_armed = armed
        if armed:
            self.get_logger().info('head_slide check armed: the face outline or the body below '
                                   'the face stayed put in the turns, a sideways lean of the whole '
                                   'head is refused')
        elif armed is not None:
            self.get_logger().warn('head_slide check off: the face outline moved with the eyes '
                                   'in the first turns (a photo?); a sideways lean reads as a turn')

    def _publish_diagnostics(self) -> None:
        if self._turn is not None and self._now() >= self._turn_deadline:
            self._finish_turn(False, 'geometry not calibrated: no frames during the turn')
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
        counts = self._processor.plausibility.counts
        st.values += [KeyValue(key=f'rejected_{r}', value=str(counts[r])) for r in REASONS]
        armed = self._processor.plausibility.slide_armed
        st.values.append(KeyValue(key='head_slide_check', value={None: 'learning', True: 'armed',
                                                                 False: 'off'}[armed]))
        self._frames = self._rejected = self._valid = self._flow_valid = 0
        self._last_error = ''
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[st]))


def main(args=None) -> None:
    """Run vision_node until shutdown."""
    run('vision_node', VisionNode, args, coroutines=True)   # async calibrate_geometry


if __name__ == '__main__':
    main()
