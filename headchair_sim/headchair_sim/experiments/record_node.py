"""``headchair_record``: record every topic of the graph into a rosbag2 MCAP (rosbags).

Topics listed in ``topics`` are subscribed at start-up, before their publishers exist, so a
recorder started ahead of the graph misses no first message; any other topic is picked up by
periodic discovery with a QoS chosen to match its publishers (reliable when they all are,
transient-local when they all are, so a latched /headchair/estop is recorded too). The
callbacks only hand the raw CDR bytes to BagRecorder, which writes on its own thread.
"""
from __future__ import annotations

import argparse
import sys
from datetime import datetime
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from headchair_common.process import make_executor, ros_process, spin_until
import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness
from rosbags.interfaces import QosReliability, QosTime

from .bagwriter import BagRecorder
from .errors import ExperimentError
from .typestore import build_typestore, message_class


def _qos_record(qos: QoSProfile) -> Qos:
    """The QoS stored in the bag's metadata (what a replay offers again)."""
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, qos.depth,
               QosReliability[qos.reliability.name], QosDurability[qos.durability.name],
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


def parse_topic_spec(spec: str) -> tuple:
    """'/name:pkg/msg/Type[:latched]' -> (name, type, latched); ExperimentError if malformed."""
    parts = spec.split(':')
    if len(parts) not in (2, 3) or not parts[0].startswith('/') or parts[1].count('/') != 2 or (
            len(parts) == 3 and parts[2] != 'latched'):
        raise ExperimentError(f'bad topic entry {spec!r}: expected /name:pkg/msg/Type[:latched]')
    return parts[0], parts[1], len(parts) == 3


class RecordNode(Node):
    """Subscribes raw to the graph's topics and feeds a BagRecorder."""

    def __init__(self, **kwargs) -> None:
        super().__init__('headchair_record', **kwargs)
        str_array = ParameterType.PARAMETER_STRING_ARRAY
        self.declare_parameter('output', '', ParameterDescriptor(
            description='bag folder to create (must not exist); empty: out/bag_<time>',
            read_only=True))
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            type=str_array, read_only=True,
            description='topics subscribed at start: /name:pkg/msg/Type[:latched]'))
        self.declare_parameter('discover', True, ParameterDescriptor(
            description='also record every other topic that appears in the graph',
            read_only=True))
        self.declare_parameter('exclude', ['/parameter_events'], ParameterDescriptor(
            description='topics never recorded', read_only=True))
        self.declare_parameter('depth', 50, ParameterDescriptor(
            description='subscription queue depth (messages): room while the executor is busy',
            read_only=True))
        self.declare_parameter('discovery_period', 0.2, ParameterDescriptor(
            description='seconds between graph discoveries of new topics', read_only=True))
        out = self.get_parameter('output').value or f'out/bag_{datetime.now():%Y%m%d_%H%M%S}'
        self.output = Path(out)
        self._exclude = set(self.get_parameter('exclude').value or [])
        self._depth = int(self.get_parameter('depth').value)
        # Under a namespace the recorder records that graph only, under the contract's names.
        self._ns = self.get_namespace().rstrip('/')
        self.recorder = BagRecorder(self.output, build_typestore())
        self.recorder.open()
        self._subs: Dict[str, object] = {}
        self._failed: set = set()
        try:
            specs = list(self.get_parameter('topics').value or [])
        except ParameterUninitializedException:
            specs = []
        for spec in specs:
            name, msgtype, latched = parse_topic_spec(spec)
            self._subscribe(name, msgtype, ReliabilityPolicy.RELIABLE,
                            DurabilityPolicy.TRANSIENT_LOCAL if latched
                            else DurabilityPolicy.VOLATILE)
        if self.get_parameter('discover').value:
            self._discover()
            self.create_timer(float(self.get_parameter('discovery_period').value),
                              self._discover)
        self.get_logger().info(f'recording into {self.output}')

    def _subscribe(self, topic: str, msgtype: str, reliability: ReliabilityPolicy,
                   durability: DurabilityPolicy, offered: Optional[QoSProfile] = None) -> None:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self._depth,
                         reliability=reliability, durability=durability)
        try:
            cls = message_class(msgtype)
            self.recorder.add_topic(topic, msgtype, [_qos_record(offered or qos)])
        except (ImportError, AttributeError, ValueError, ExperimentError) as exc:
            self._failed.add(topic)
            self.get_logger().error(f'cannot record {topic} ({msgtype}): {exc}')
            return
        self._subs[topic] = self.create_subscription(
            cls, self._ns + topic, lambda data, t=topic: self._on_message(t, data), qos, raw=True)

    def _on_message(self, topic: str, data: bytes) -> None:
        self.recorder.write(topic, data, self.get_clock().now().nanoseconds)

    def _discover(self) -> None:
        for full, types in self.get_topic_names_and_types():
            if self._ns and not full.startswith(self._ns + '/'):
                continue
            topic = full[len(self._ns):]
            if topic in self._subs or topic in self._failed or topic in self._exclude:
                continue
            if len(types) != 1:
                self._failed.add(topic)
                self.get_logger().error(f'not recording {topic}: several types {types}')
                continue
            pubs = self.get_publishers_info_by_topic(full)
            if not pubs:
                continue
            profiles = [p.qos_profile for p in pubs]
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in profiles)
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in profiles)
            self._subscribe(topic, types[0],
                            ReliabilityPolicy.RELIABLE if reliable
                            else ReliabilityPolicy.BEST_EFFORT,
                            DurabilityPolicy.TRANSIENT_LOCAL if latched
                            else DurabilityPolicy.VOLATILE, profiles[0])
            self.get_logger().info(f'recording {topic} ({types[0]})')

    def close(self) -> str:
        """Flush the bag (call after spinning stopped); return a one-line account of it."""
        self.recorder.close()
        stats = self.recorder.stats()
        return (f'wrote {sum(stats.written.values())} of {sum(stats.received.values())} '
                f'received messages on {len(stats.written)} topics to {self.output}')


def _overrides(argv: Sequence[str]) -> List[Parameter]:
    parser = argparse.ArgumentParser(
        prog='headchair_record',
        description='Record the headchair graph into a rosbag2 MCAP folder (rosbags storage, '
                    'message definitions embedded; opens in Foxglove). Ctrl-C or SIGTERM '
                    'flushes and closes the bag.')
    parser.add_argument('-o', '--output', help='bag folder to create (default out/bag_<time>)')
    parser.add_argument('--topics', nargs='+', metavar='/NAME:PKG/msg/TYPE[:latched]',
                        help='subscribe to these at start (also settable by --params-file)')
    parser.add_argument('--no-discover', action='store_true',
                        help='record only --topics / the topics parameter')
    ns = parser.parse_args(argv)
    params = []
    if ns.output:
        params.append(Parameter('output', value=ns.output))
    if ns.topics:
        params.append(Parameter('topics', value=ns.topics))
    if ns.no_discover:
        params.append(Parameter('discover', value=False))
    return params


def main(args: Optional[List[str]] = None) -> None:
    """Entry point of ``headchair_record``."""
    argv = sys.argv if args is None else args
    overrides = _overrides(rclpy.utilities.remove_ros_args(argv)[1:])
    with ros_process(argv):
        node: Optional[RecordNode] = None
        executor = make_executor()
        try:
            node = RecordNode(parameter_overrides=overrides)
            executor.add_node(node)
            spin_until(executor)
        except ExperimentError as exc:
            print(f'headchair_record: {exc}', file=sys.stderr)
            raise SystemExit(2) from None
        finally:
            executor.shutdown(timeout_sec=1.0)
            if node is not None:
                # stderr, not the logger: after a signal the context (and /rosout) is gone.
                print(f'headchair_record: {node.close()}', file=sys.stderr)
                node.destroy_node()


if __name__ == '__main__':
    main()
