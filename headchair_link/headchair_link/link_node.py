"""link_node: one end of the authenticated link between the camera and the chair computer.

The process holds two DDS participants. The local one is on this computer's graph domain with
loopback-only discovery: it subscribes to what this end sends and republishes what it receives,
under the public topic names. The link one is on a separate domain (``link_domain``) with network
discovery and only carries ``headchair_link/<topic>`` topics of type std_msgs/UInt8MultiArray,
each message a signed frame (core.frame). So the local graph never subscribes to anything a
network peer publishes; only frames that verify (key, stamp window, sequence, allowed channel)
are republished, and every other one is dropped and counted on /diagnostics.

When the link is lost (no authenticated frame for ``link_timeout``), the chair end disables the
gate (``headchair/enable`` false) so the chair does not drive off on its own when the link comes
back; the user enables it again. The gate's own head watchdog stops the chair first either way.
"""
from __future__ import annotations

import array
import importlib
import os
import pathlib
import threading
import time
from typing import Dict, List, Optional

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from headchair_common.params import check_declared, descriptor
from headchair_common.process import ros_process
from headchair_control.parameters import declare
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header, UInt8MultiArray
from std_srvs.srv import SetBool

from .core import (DEFAULT_KEY_FILE, DROP_REASONS, HEARTBEAT, LINK_PREFIX, ROLES, SPLITS, Channel,
                   KeyFileError, LinkWatch, ReplayConfig, Signer, Verifier, channels, read_key)

ENABLE = 'headchair/enable'


def get_message(type_name: str) -> type:
    """The message class of 'pkg/msg/Type' (the channel table names its types this way)."""
    pkg, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _qos(reliable: bool, depth: int) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT)


class LinkNode(Node):
    """The local side: parameters, key, local topics, link watch, diagnostics, disable on loss."""

    def __init__(self, **kwargs) -> None:
        super().__init__('link_node', **kwargs)
        self.role = declare(self, 'role', 'chair', 'vision: sends what the split carries; '
                            'chair: receives it', choices=ROLES)
        self.split = declare(self, 'split', 'angles', 'angles: vision runs with the camera, '
                             'angles cross; images: JPEG frames cross, vision runs on the chair',
                             choices=tuple(SPLITS))
        self.link_domain = int(self.declare_parameter('link_domain', 100, descriptor(
            'ROS_DOMAIN_ID of the link participant; never the domain of this graph', 0, 232,
            integer=True)).value)
        key_file = declare(self, 'key_file', str(DEFAULT_KEY_FILE),
                           'pairing key (headchair_pair), mode 600')
        window = declare(self, 'stamp_window', 0.5, 'largest |our clock - sender stamp| (s) of '
                         'an accepted frame; the clocks must be synchronized well inside it',
                         0.05, 10.0)
        self.heartbeat_rate = declare(self, 'heartbeat_rate', 20.0, 'heartbeat frames per '
                                      'second each way (Hz)', 1.0, 100.0)
        timeout = declare(self, 'link_timeout', 0.5, 'no authenticated frame for this long (s): '
                          'link lost (a shorter gap is only a late pose to the gate)', 0.05, 5.0)
        self.disable_on_loss = declare(self, 'disable_on_loss', True, 'chair end: disable the '
                                       'gate when the link is lost, so only the user re-enables')
        self.discovery = declare(self, 'link_discovery', 'subnet', 'subnet (multicast on the '
                                 'link network) or static (only link_peers)',
                                 choices=('subnet', 'static'))
        self.peers = declare(self, 'link_peers', '', 'static: semicolon-separated addresses of '
                             'the other computer(s) (ROS_STATIC_PEERS on the link domain)')
        local = int(os.environ.get('ROS_DOMAIN_ID', '0'))
        if self.link_domain == local:
            raise ValueError(f'link_domain {self.link_domain} is the domain of this graph: the '
                             'local graph would see the network')
        key = read_key(pathlib.Path(key_file))
        ch = channels(self.split)
        self.sends: List[Channel] = list(ch) if self.role == 'vision' else []
        self.receives: List[Channel] = list(ch) if self.role == 'chair' else []
        self.lock = threading.Lock()
        self.signer = Signer(key)
        self.verifier = Verifier(key, [c.topic for c in self.receives] + [HEARTBEAT],
                                 ReplayConfig(window_s=window))
        self.watch = LinkWatch(timeout)
        self.sent = 0
        self.local_pubs = {c.topic: self.create_publisher(get_message(c.msg_type), c.topic,
                                                          _qos(c.reliable, c.depth))
                           for c in self.receives}
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self._enable = self.create_client(SetBool, ENABLE)
        self._disable_pending = False
        self._disable_future = None
        self.create_timer(0.02, self._poll)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f'{self.role} end, split {self.split}, key {self.verifier.key_id}, link domain '
            f'{self.link_domain} ({self.discovery}); sends {[c.topic for c in self.sends]}, '
            f'receives {[c.topic for c in self.receives]}')

    def link_env(self) -> Dict[str, str]:
        """Discovery settings of the link participant (read by rcl at its init)."""
        if self.discovery == 'static':
            return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', 'ROS_STATIC_PEERS': self.peers}
        return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': self.peers}

    def on_frame(self, data: bytes) -> None:
        """A frame from the link (link executor thread): verify, republish if good."""
        now = time.monotonic()
        with self.lock:
            verdict = self.verifier.check(data, time.time_ns())
            if verdict.frame is not None:
                came_up = self.watch.good(now)
        if verdict.frame is None:
            self.get_logger().warning(f'dropped a {verdict.reason} frame: {verdict.detail}',
                                      throttle_duration_sec=1.0)
            return
        if came_up:
            self.get_logger().info('link up: authenticated frames arriving'
                                   + (' (the gate stays disabled until the user enables it)'
                                      if self.role == 'chair' and self.watch.losses else ''))
        if verdict.frame.channel != HEARTBEAT:
            self.local_pubs[verdict.frame.channel].publish(verdict.frame.payload)

    def sign(self, channel: str, payload: bytes) -> UInt8MultiArray:
        """The link message for ``payload`` (any thread)."""
        with self.lock:
            data = self.signer.sign(channel, payload, time.time_ns())
            self.sent += 1
        return UInt8MultiArray(data=array.array('B', data))

    def _poll(self) -> None:
        with self.lock:
            lost = self.watch.poll(time.monotonic())
        if lost:
            self.get_logger().error(f'link lost: no authenticated frame for '
                                    f'{self.watch.timeout_s:.2f} s')
            self._publish_diagnostics()
            if self.role == 'chair' and self.disable_on_loss:
                self._disable_pending = True
        if self._disable_pending and self._disable_future is None:
            if self._enable.service_is_ready():
                self._disable_future = self._enable.call_async(SetBool.Request(data=False))
                self._disable_future.add_done_callback(self._on_disabled)
            else:
                self.get_logger().error(f'link lost and {ENABLE} not available to disable the '
                                        'gate', throttle_duration_sec=2.0)

    def _on_disabled(self, future) -> None:
        self._disable_future = None
        res = future.result()
        if res is not None:     # retried on the next poll otherwise
            self._disable_pending = False
            self.get_logger().warning(f'gate disabled after the link loss: {res.message}')

    def _publish_diagnostics(self) -> None:
        with self.lock:
            healthy, age = self.watch.age(time.monotonic())
            counts = dict(self.verifier.dropped, accepted=self.verifier.accepted, sent=self.sent,
                          link_losses=self.watch.losses)
        st = DiagnosticStatus(name=f'headchair_link: {self.role}', hardware_id=self.verifier.key_id)
        if healthy:
            st.level, st.message = DiagnosticStatus.OK, 'link up'
        elif self.watch.last_good is None:
            st.level, st.message = DiagnosticStatus.WARN, 'no authenticated frame yet'
        else:
            st.level, st.message = DiagnosticStatus.ERROR, f'link lost {age:.1f} s ago'
        if any(counts[r] for r in DROP_REASONS):
            st.level = max(st.level, DiagnosticStatus.WARN)
            st.message += '; dropped ' + ', '.join(f'{counts[r]} {r}' for r in DROP_REASONS
                                                   if counts[r])
        st.values = [KeyValue(key=k, value=str(v)) for k, v in counts.items()]
        st.values.append(KeyValue(key='seconds_since_good_frame', value=f'{age:.3f}'))
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[st]))


class LinkSide(Node):
    """The link participant's node: signed frames out, frames in, heartbeat."""

    def __init__(self, end: LinkNode, **kwargs) -> None:
        super().__init__(f'link_node_{end.role}', **kwargs)
        self._end = end
        self._pubs = {c.topic: self.create_publisher(UInt8MultiArray, c.link_topic,
                                                     _qos(c.reliable, c.depth))
                      for c in end.sends}
        self._beat = self.create_publisher(UInt8MultiArray, LINK_PREFIX + f'{end.role}/heartbeat',
                                           _qos(False, 1))
        for c in end.receives:
            self.create_subscription(UInt8MultiArray, c.link_topic, self._on_link,
                                     _qos(c.reliable, c.depth))
        other = 'chair' if end.role == 'vision' else 'vision'
        self.create_subscription(UInt8MultiArray, LINK_PREFIX + f'{other}/heartbeat',
                                 self._on_link, _qos(False, 1))
        self.create_timer(1.0 / end.heartbeat_rate,
                          lambda: self._beat.publish(end.sign(HEARTBEAT, b'')))

    def _on_link(self, msg: UInt8MultiArray) -> None:
        self._end.on_frame(msg.data.tobytes() if hasattr(msg.data, 'tobytes') else bytes(msg.data))

    def forward(self, channel: str, payload: bytes) -> None:
        """Sign a local message (raw CDR) and send it on its link topic."""
        self._pubs[channel].publish(self._end.sign(channel, payload))


def main(args: Optional[List[str]] = None) -> None:
    """Run both participants until shutdown; a key or parameter problem exits 1 with one line."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)
    with ros_process(args):
        end: Optional[LinkNode] = None
        side: Optional[LinkSide] = None
        link_ctx = Context()
        local_ex = SingleThreadedExecutor()
        stop = threading.Event()
        spinner: Optional[threading.Thread] = None
        try:
            try:
                end = LinkNode()
                check_declared(end)
            except (KeyFileError, ValueError) as exc:
                print(f'link_node: {exc}', flush=True)
                raise SystemExit(1) from None
            os.environ.update(end.link_env())
            rclpy.init(context=link_ctx, domain_id=end.link_domain)
            link_ex = SingleThreadedExecutor(context=link_ctx)
            side = LinkSide(end, context=link_ctx)
            for c in end.sends:
                end.create_subscription(get_message(c.msg_type), c.topic,
                                        lambda data, ch=c.topic: side.forward(ch, data),
                                        _qos(c.reliable, c.depth), raw=True)
            link_ex.add_node(side)
            spinner = threading.Thread(target=_spin, args=(link_ex, link_ctx, stop), daemon=True,
                                       name='link-executor')
            spinner.start()
            local_ex.add_node(end)
            local_ex.spin()
        finally:
            stop.set()
            if spinner is not None:
                spinner.join(timeout=2.0)
            local_ex.shutdown(timeout_sec=1.0)
            if side is not None:
                side.destroy_node()
            link_ctx.try_shutdown()
            if end is not None:
                end.destroy_node()


def _spin(executor: SingleThreadedExecutor, context: Context, stop: threading.Event) -> None:
    while context.ok() and not stop.is_set():
        try:
            executor.spin_once(timeout_sec=0.1)
        except Exception:       # shutdown races (rclpy#1166): the context is going away
            if context.ok():
                raise
            return


if __name__ == '__main__':
    main()
