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

In the angles split the chair end also offers ``headchair/vision/calibrate`` and passes the call
to vision_node on the other computer as a signed request (refused while the chair is enabled,
as vision_node refuses it where it can see the gate).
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
from headchair_common.process import make_executor, ros_process, spin_until
from headchair_control.parameters import declare
from headchair_msgs.msg import ControlStatus
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.context import Context
from rclpy.executors import Executor, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header, UInt8MultiArray
from std_srvs.srv import SetBool, Trigger

from headchair_common.qos import latched_qos

from .core import (CALIBRATE_ANSWER, CALIBRATE_REQUEST, DEFAULT_KEY_FILE, DROP_REASONS, HEARTBEAT,
                   LINK_PREFIX, ROLES, SPLITS, Channel, KeyFileError, LinkWatch, PendingCalls,
                   ReplayConfig, Signer, Verifier, channels, decode_request, encode_answer,
                   encode_request, read_key)

ENABLE = 'headchair/enable'


def get_message(type_name: str) -> type:
    """The message class of 'pkg/msg/Type' (the channel table names its types this way)."""
    pkg, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _qos(reliable: bool, depth: int, latched: bool = False) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def local_qos(c: Channel) -> QoSProfile:
    """QoS of a channel's topic on the local graph (latched where the topic is)."""
    return _qos(c.reliable, c.depth, c.latched)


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
        self.remote_calibrate = self.split == 'angles'    # vision_node is on the other computer
        calls = ([CALIBRATE_ANSWER] if self.role == 'chair' else [CALIBRATE_REQUEST]) \
            if self.remote_calibrate else []
        self.lock = threading.Lock()
        self.signer = Signer(key)
        self.verifier = Verifier(key, [c.topic for c in self.receives] + [HEARTBEAT] + calls,
                                 ReplayConfig(window_s=window))
        self.side: Optional['LinkSide'] = None        # set once the link participant exists
        self._calls = PendingCalls()
        self._gate_enabled = True                     # refuse until the gate has said otherwise
        self._gate_heard = threading.Event()
        if self.remote_calibrate and self.role == 'chair':
            self.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                     latched_qos())
            self.create_service(Trigger, CALIBRATE_REQUEST, self._on_calibrate,
                                callback_group=MutuallyExclusiveCallbackGroup())  # it waits
        self._vision_calibrate = self.create_client(Trigger, CALIBRATE_REQUEST) \
            if self.remote_calibrate and self.role == 'vision' else None
        self.watch = LinkWatch(timeout)
        self.sent = 0
        self.local_pubs = {c.topic: self.create_publisher(get_message(c.msg_type), c.topic,
                                                          local_qos(c))
                           for c in self.receives}
        self._latched_in: Dict[str, bytes] = {c.topic: b'' for c in self.receives if c.latched}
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
        channel, payload = verdict.frame.channel, verdict.frame.payload
        if channel == CALIBRATE_REQUEST:
            self._call_vision(payload)
        elif channel == CALIBRATE_ANSWER:
            if not self._calls.answer(payload):
                self.get_logger().warning('a calibration answer nobody waits for (too late)')
        elif channel != HEARTBEAT and self._latched_in.get(channel) != payload:
            if channel in self._latched_in:     # a latched topic is sent again every second
                self._latched_in[channel] = payload
            self.local_pubs[channel].publish(payload)

    # --- vision's calibration across the link ---------------------------------------------------
    def _on_gate(self, msg: ControlStatus) -> None:
        self._gate_enabled = bool(msg.enabled)
        self._gate_heard.set()

    def _on_calibrate(self, request: Trigger.Request,
                      response: Trigger.Response) -> Trigger.Response:
        """Chair end: pass the call to vision_node on the other computer and wait its answer."""
        # A call right after start may come before the gate's first heartbeat reached us: wait
        # for it (this callback has a thread of its own) rather than refuse a disabled chair.
        self._gate_heard.wait(2.0)
        with self.lock:
            healthy, _ = self.watch.age(time.monotonic())
        if self._gate_enabled:
            response.success, response.message = False, (
                'refused: the chair is enabled (or its gate not heard yet); disable it with '
                'headchair/enable false first')
        elif not healthy or self.side is None:
            response.success, response.message = False, 'refused: the link to vision is down'
        else:
            call_id = self._calls.new()
            self.side.forward(CALIBRATE_REQUEST, encode_request(call_id))
            answer = self._calls.wait(call_id, 3.0)
            response.success, response.message = answer if answer is not None else (
                False, 'no answer from vision across the link in 3 s')
        self.get_logger().info(f'vision calibration across the link: {response.message}')
        return response

    def _call_vision(self, payload: bytes) -> None:
        """Vision end: call the local vision_node and send its answer back."""
        call_id = decode_request(payload)
        client = self._vision_calibrate
        if client is None or not client.service_is_ready():
            self.side.forward(CALIBRATE_ANSWER, encode_answer(
                call_id, False, f'{CALIBRATE_REQUEST} not offered on the vision computer'))
            return
        future = client.call_async(Trigger.Request())

        def done(f) -> None:
            res = f.result()
            ok, message = (res.success, res.message) if res is not None else (
                False, f'call failed: {f.exception()}')
            self.side.forward(CALIBRATE_ANSWER, encode_answer(call_id, ok, message))
        future.add_done_callback(done)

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
        if end.remote_calibrate:        # the request goes to vision, the answer comes back
            out, back = (CALIBRATE_REQUEST, CALIBRATE_ANSWER) if end.role == 'chair' else \
                (CALIBRATE_ANSWER, CALIBRATE_REQUEST)
            self._pubs[out] = self.create_publisher(UInt8MultiArray, LINK_PREFIX + out,
                                                    _qos(True, 5))
            self.create_subscription(UInt8MultiArray, LINK_PREFIX + back, self._on_link,
                                     _qos(True, 5))
        self._latched: Dict[str, bytes] = {}          # last payload of each latched channel
        self.create_timer(1.0, self._resend_latched)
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

    def forward(self, channel: str, payload: bytes, latched: bool = False) -> None:
        """Sign a local message (raw CDR) and send it on its link topic."""
        if latched:
            self._latched[channel] = payload
        self._pubs[channel].publish(self._end.sign(channel, payload))

    def _resend_latched(self) -> None:
        for channel, payload in list(self._latched.items()):
            self._pubs[channel].publish(self._end.sign(channel, payload))


def main(args: Optional[List[str]] = None) -> None:
    """Run both participants until shutdown; a key or parameter problem exits 1 with one line."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)
    with ros_process(args):
        end: Optional[LinkNode] = None
        side: Optional[LinkSide] = None
        link_ctx = Context()
        local_ex = MultiThreadedExecutor(num_threads=2)   # a remote call waits in one thread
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
            link_ex = make_executor(context=link_ctx)
            side = LinkSide(end, context=link_ctx)
            end.side = side
            for c in end.sends:
                end.create_subscription(get_message(c.msg_type), c.topic,
                                        lambda data, c=c: side.forward(c.topic, data, c.latched),
                                        local_qos(c), raw=True)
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


def _spin(executor: Executor, context: Context, stop: threading.Event) -> None:
    try:
        spin_until(executor, stop.is_set, context)
    except Exception:           # shutdown races (rclpy#1166): the context is going away
        if context.ok():
            raise


if __name__ == '__main__':
    main()
