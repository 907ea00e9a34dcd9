"""fusion_node: /headchair/pose/{homography,flow} -> /headchair/head (paper section 2.3).

Wiring only: HeadFusion (core) pairs the two estimates of each camera frame by stamp and fuses
them; this node converts messages, publishes each fused frame with that frame's stamp, and on a
timer flushes frames whose partner never came once the inputs have stopped, and publishes an
invalid pose once the camera stamp of the last valid output is ``max_age_s`` old by the node's
clock (the output is never a held value). Inputs whose camera stamp is older than ``max_age_s``
are refused (a backlog after a freeze is old data, however late it arrives). Waiting is by the
node's clock, fusion order by the stamps.
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from headchair_msgs.msg import HeadAngles
from rclpy.node import Node

from headchair_common.params import descriptor
from headchair_common.process import run_node
from headchair_common.qos import command_qos
from headchair_common.stamps import age_s, stamp_ns, stamp_to_seconds
from headchair_fusion.conversions import diagnostic_status, fused_msg, head_sample
from headchair_fusion.core import (FLOW, HOMOGRAPHY, AngleFusionConfig, FusedHead, HeadFusion,
                                   HeadFusionConfig, SourceConfig, VarianceMode)

_DEG = math.pi / 180.0


def _spec() -> dict:
    d = descriptor
    return {
        'variance_mode': ('innovation', d(
            "Per-source variance recursion: 'innovation' (default, tracks each source's error) or "
            "'paper' (sigma^2 += lambda (beta^2 - sigma^2), the angle's second moment)")),
        'paper_lambda': (0.01, d('Damping factor of the paper recursion (paper: 0.01)', 1e-4, 1.0)),
        'innovation_lambda': (0.05, d('Damping factor of the innovation recursion', 1e-4, 1.0)),
        'accel_std': (300 * _DEG, d(
            'Head angular acceleration std of the constant-rate model (rad/s^2); small lags, '
            'large passes noise', 0.1, 100.0)),
        'gate_sigma': (4.0, d('Innovations beyond this many sigma are rejected', 1.0, 20.0)),
        'max_gap_s': (0.12, d('No absolute source accepted for longer (s of stamp time) -> output '
                              'invalid: how long outliers are bridged; 0.12 = one 10 fps frame '
                              'plus 20 ms of camera timing jitter', 0.03, 2.0)),
        'max_absent_s': (0.04, d(
            'Absolute source absent on every frame for longer (s of stamp time) -> output '
            'invalid; 0.04 bridges one frame at 30 fps (one lost in pairing), no more',
            0.0, 2.0)),
        'max_age_s': (0.15, d(
            'Inputs with a camera stamp older than this (s, node clock) are refused, and an '
            'invalid pose is published once the last valid output is this old', 0.02, 1.0)),
        'frozen_frames': (10, d('Bit-identical values in a row that mark a source frozen '
                                '(0 = off)', 0, 1000, integer=True)),
        'pair_window_s': (0.1, d('Longest wait (s, stamp time) for the other source of a frame',
                                 0.0, 1.0)),
        'source_timeout_s': (0.5, d('A source silent this long (s) is no longer waited for',
                                    0.05, 5.0)),
        'homography_floor_std': (0.3 * _DEG, d('Lowest std of beta_p / absolute pitch (rad)',
                                               1e-4, 0.5)),
        'flow_floor_std': (0.3 * _DEG, d('Lowest std of beta_f / alpha_f (rad)', 1e-4, 0.5)),
        'flow_drift_std': (0.5 * _DEG, d(
            'Drift of beta_f / alpha_f without an absolute source (rad per sqrt(s))', 0.0, 0.5)),
        'flow_step_std': (0.4 * _DEG, d(
            'Std of one frame-to-frame flow step used as a rate measurement (rad)', 1e-5, 0.5)),
        'flow_scale_std': (0.1, d(
            'Relative gain error of beta_f / alpha_f: their std grows by this times the angle '
            'travelled since they last agreed with the absolute source', 0.0, 1.0)),
        'timer_period_s': (0.05, d('Period (s) of the flush / expiry / diagnostics timer',
                                   0.01, 1.0)),
        'frame_id': ('camera_optical_frame', d('frame_id of /headchair/head')),
    }


def fusion_config(p: dict) -> HeadFusionConfig:
    """Core settings from the node's parameter values."""
    mode = VarianceMode(p['variance_mode'])
    lam = p['paper_lambda'] if mode is VarianceMode.PAPER else p['innovation_lambda']
    sources = (SourceConfig(HOMOGRAPHY, floor_variance=p['homography_floor_std'] ** 2,
                            initial_variance=max(p['homography_floor_std'], _DEG) ** 2),
               SourceConfig(FLOW, relative=True, floor_variance=p['flow_floor_std'] ** 2,
                            initial_variance=max(p['flow_floor_std'], _DEG) ** 2,
                            drift_variance_per_s=p['flow_drift_std'] ** 2,
                            step_std=p['flow_step_std'], scale_std=p['flow_scale_std']))
    angle = AngleFusionConfig(sources=sources, accel_std=p['accel_std'], variance_mode=mode,
                              variance_lambda=lam, gate_sigma=p['gate_sigma'],
                              max_gap_s=p['max_gap_s'], max_absent_s=p['max_absent_s'],
                              frozen_frames=p['frozen_frames'])
    return HeadFusionConfig(beta=angle, alpha=angle, pair_window_s=max(p['pair_window_s'], 1e-3),
                            source_timeout_s=p['source_timeout_s'], max_age_s=p['max_age_s'])


class FusionNode(Node):
    """Fuses the homography and optical-flow head angles into /headchair/head."""

    def __init__(self, **kwargs) -> None:
        super().__init__('fusion_node', **kwargs)
        p = {name: self.declare_parameter(name, default, desc).value
             for name, (default, desc) in _spec().items()}
        if p['variance_mode'] not in {m.value for m in VarianceMode}:
            raise ValueError(f"variance_mode must be 'innovation' or 'paper', got "
                             f"{p['variance_mode']!r}")
        self._frame_id = p['frame_id']
        self._fusion = HeadFusion(fusion_config(p))
        self._max_age_ns = int(p['max_age_s'] * 1e9)
        self._window_ns = int(p['pair_window_s'] * 1e9)
        self._last_input_ns = 0
        self._last_valid_ns = 0  # camera stamp of the last valid output
        self._expired_sent = False
        # Camera stamps of frames waiting in the fusion: published back exactly (a float seconds
        # round trip loses ~100 ns at epoch magnitudes).
        self._stamps: dict[float, Time] = {}
        self._pub = self.create_publisher(HeadAngles, 'headchair/head', command_qos())
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self.create_subscription(HeadAngles, 'headchair/pose/homography',
                                 lambda m: self._on_pose(HOMOGRAPHY, m), command_qos())
        self.create_subscription(HeadAngles, 'headchair/pose/flow',
                                 lambda m: self._on_pose(FLOW, m), command_qos())
        self.create_timer(p['timer_period_s'], self._on_timer)
        self.create_timer(1.0, self._publish_diagnostics)

    def _on_pose(self, source: str, msg: HeadAngles) -> None:
        now_ns = self.get_clock().now().nanoseconds
        self._last_input_ns = now_ns
        stale = self._fusion.stale_rejected
        before = (self._fusion.nan_rejected, self._fusion.out_of_order)
        fused = self._fusion.add(source, head_sample(msg), now_ns * 1e-9)
        if self._fusion.stale_rejected != stale:
            self.get_logger().warning(
                f'refused a {source} pose {age_s(now_ns, msg.header.stamp):.3f} s old by its '
                f'camera stamp (limit {self._max_age_ns * 1e-9:.2f} s)', throttle_duration_sec=2.0)
            return
        if len(self._stamps) < 1000:
            self._stamps.setdefault(stamp_to_seconds(msg.header.stamp), msg.header.stamp)
        self._publish(fused)
        if (self._fusion.nan_rejected, self._fusion.out_of_order) != before:
            self.get_logger().warning(
                f'rejected a {source} pose stamped '
                f'{stamp_to_seconds(msg.header.stamp):.3f}: NaN or '
                f'out of order (counts on /diagnostics)', throttle_duration_sec=2.0)

    def _on_timer(self) -> None:
        now = self.get_clock().now()
        if self._last_input_ns and now.nanoseconds - self._last_input_ns > self._window_ns:
            self._publish(self._fusion.flush())  # inputs stopped: a partner will not come
        if self._last_valid_ns and not self._expired_sent and (
                now.nanoseconds - self._last_valid_ns > self._max_age_ns):
            self._expired_sent = True  # once per outage; the last message stays invalid
            self.get_logger().warning('no fresh head pose input: /headchair/head invalid',
                                      throttle_duration_sec=5.0)
            self._pub.publish(fused_msg(HeadFusion.invalid(now.nanoseconds * 1e-9),
                                        self._frame_id, now.to_msg()))

    def _publish(self, frames: list[FusedHead]) -> None:
        now_ns = self.get_clock().now().nanoseconds
        for fused in frames:
            stamp = self._stamps.pop(fused.stamp_s, None)
            if now_ns - int(fused.stamp_s * 1e9) > self._max_age_ns:
                continue  # released too late (a freeze, a partner that never came): old news
            if fused.beta.valid:
                self._last_valid_ns = stamp_ns(stamp) if stamp is not None else int(
                    fused.stamp_s * 1e9)
                self._expired_sent = False
            self._pub.publish(fused_msg(fused, self._frame_id, stamp))
            for t in [t for t in self._stamps if t < fused.stamp_s]:
                del self._stamps[t]  # rejected or never-fused frames

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [diagnostic_status(self._fusion)]
        self._diag_pub.publish(msg)


def main(args=None) -> None:
    """Run fusion_node until shutdown."""
    run_node('fusion_node', FusionNode, args, startup_errors=(ValueError,))


if __name__ == '__main__':
    main()
