"""``headchair_replay BAG``: publish a recorded experiment again, at its recorded pace.

Raw CDR bytes go straight to ``Publisher.publish`` (rclpy 7.1 publishes ``bytes`` as a serialized
message), with the QoS the bag says the topic was offered with. Pacing runs on its own thread
against a monotonic clock (sleep until each message is due), so a busy executor cannot stretch
the replay; at the end the worst lag behind schedule is logged.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Dict, List, Optional

from headchair_common.process import make_executor, ros_process, spin_until
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .errors import ExperimentError
from .replay import BagTopic, ReplaySource, shift_header_stamp
from .typestore import message_class


def _qos(topic: BagTopic) -> QoSProfile:
    if topic.qos is None:
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    reliability = ReliabilityPolicy.BEST_EFFORT if topic.qos.reliability.name == 'BEST_EFFORT' \
        else ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.TRANSIENT_LOCAL \
        if topic.qos.durability.name == 'TRANSIENT_LOCAL' else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, topic.qos.depth),
                      reliability=reliability, durability=durability)


class ReplayNode(Node):
    """Publishes a ReplaySource's messages on a pacing thread; ``done`` is set at the end."""

    def __init__(self, source: ReplaySource, rate: float = 1.0, loop: bool = False,
                 restamp: bool = True, wait_subscribers: float = 2.0,
                 wait_for: Optional[Dict[str, int]] = None, **kwargs) -> None:
        super().__init__('headchair_replay', **kwargs)
        if not rate > 0.0:
            raise ExperimentError(f'--rate must be > 0, got {rate}')
        self.source, self.rate, self.loop, self.restamp = source, rate, loop, restamp
        self._wait = wait_subscribers
        self._wait_for = wait_for or {t: 1 for t in source.topics}
        unknown = set(self._wait_for) - set(source.topics)
        if unknown:
            raise ExperimentError(f'--wait-for names topics not replayed: {sorted(unknown)}')
        self.published: Dict[str, int] = {t: 0 for t in source.topics}
        self.max_lag_s = 0.0
        self.done = threading.Event()
        self._stop = threading.Event()
        self._pubs: Dict[str, Publisher] = {}
        for name, topic in source.topics.items():
            # A bag holds the contract's names; published relative, they land in this node's
            # namespace (the root one: the same names).
            self._pubs[name] = self.create_publisher(message_class(topic.msgtype),
                                                     name.lstrip('/'), _qos(topic))
        self._thread = threading.Thread(target=self._run, name='replay', daemon=True)
        self._thread.start()

    def _await_subscribers(self) -> None:
        deadline = time.monotonic() + self._wait
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(self._pubs[t].get_subscription_count() >= n
                   for t, n in self._wait_for.items()):
                return
            time.sleep(0.02)

    def _run(self) -> None:
        try:
            self._await_subscribers()
            while not self._stop.is_set():
                self._play_once()
                if not self.loop:
                    break
        finally:
            self.done.set()

    def _play_once(self) -> None:
        start = time.monotonic()
        shift = time.time_ns() - self.source.start_ns
        for item in self.source.items():
            due = start + item.offset_ns / 1e9 / self.rate
            delay = due - time.monotonic()
            if delay > 0 and self._stop.wait(delay):
                return
            if self._stop.is_set():
                return
            self.max_lag_s = max(self.max_lag_s, time.monotonic() - due)
            data = item.data
            if self.restamp and self.source.topics[item.topic].stamped:
                data = shift_header_stamp(data, shift)
            self._pubs[item.topic].publish(data)
            self.published[item.topic] += 1

    def flush(self, timeout: float = 2.0) -> None:
        """Wait until reliable subscribers acknowledged everything (before the process exits)."""
        for pub in self._pubs.values():
            pub.wait_for_all_acked(Duration(seconds=timeout))

    def stop(self) -> None:
        """Stop publishing and wait for the pacing thread."""
        self._stop.set()
        self._thread.join(timeout=2.0)


def _parse(argv: List[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='headchair_replay',
        description='Publish a rosbag2 recording (e.g. from headchair_record) at its recorded '
                    'rate, so an experiment can be fed back through the graph.')
    parser.add_argument('bag', help='rosbag2 folder')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1.0)')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics (default: all)')
    parser.add_argument('--keep-stamps', action='store_true',
                        help='publish header stamps as recorded (default: shift them to now, '
                             'so downstream staleness checks accept the replay)')
    parser.add_argument('--wait-subscribers', type=float, default=2.0, metavar='S',
                        help='wait up to S seconds for subscribers before the first message')
    parser.add_argument('--wait-for', nargs='+', default=[], metavar='TOPIC:N',
                        help='what to wait for: N subscribers on TOPIC (default: one on every '
                             'replayed topic)')
    ns = parser.parse_args(argv)
    try:
        ns.wait_for = {t: int(n) for t, n in (w.rsplit(':', 1) for w in ns.wait_for)}
    except ValueError:
        parser.error(f'--wait-for takes TOPIC:N, got {ns.wait_for}')
    return ns


def main(args: Optional[List[str]] = None) -> None:
    """Entry point of ``headchair_replay``."""
    argv = sys.argv if args is None else args
    ns = _parse(rclpy.utilities.remove_ros_args(argv)[1:])
    try:
        source = ReplaySource(ns.bag, ns.topics)
    except ExperimentError as exc:
        print(f'headchair_replay: {exc}', file=sys.stderr)
        raise SystemExit(2) from None
    with ros_process(argv):
        try:
            node = ReplayNode(source, ns.rate, ns.loop, not ns.keep_stamps, ns.wait_subscribers,
                              ns.wait_for)
        except ExperimentError as exc:
            print(f'headchair_replay: {exc}', file=sys.stderr)
            raise SystemExit(2) from None
        executor = make_executor()
        executor.add_node(node)
        try:
            spin_until(executor, node.done.is_set)
            node.flush()
            node.get_logger().info(
                f'published {sum(node.published.values())} messages; worst lag behind '
                f'schedule {node.max_lag_s * 1e3:.1f} ms')
        finally:
            node.stop()
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()


if __name__ == '__main__':
    main()
