"""A laptop on the same network that tries to steer the chair: ``python -m ... DOMAIN LINK OUT``.

It listens to the link (anyone can: the frames are signed, not encrypted) and then sends, each
``count`` times at 20 Hz: frames signed with its own key (head pitched forward and turned, and a
``cmd_vel`` command), frames with the victim's public key id but a made-up MAC, captured frames
with one payload byte changed, bare HeadAngles bytes (unsigned), and the captured frames replayed
at once (inside the stamp window) and again after the rest (outside it). It also publishes raw
HeadAngles and Twist under the graph's public names, on the link domain and on the chair's own
graph domain, and reports how many subscribers those found. Writes a JSON summary to OUT.
"""
from __future__ import annotations

import array
import json
import os
import secrets
import sys
import time
from typing import Dict, List

import rclpy
from geometry_msgs.msg import Twist
from headchair_msgs.msg import HeadAngles
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import UInt8MultiArray

from ..core import Frame, Signer, channels, sign

POSE = 'headchair/pose/homography'
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                      reliability=ReliabilityPolicy.RELIABLE)
FORGED_ANGLE = 0.2617        # 15 degrees: pitch forward and turn left, if it were believed
_EXECUTORS: List[SingleThreadedExecutor] = []


def forged_pose() -> HeadAngles:
    """A head pitched forward and turned left, valid, with a marker variance."""
    m = HeadAngles(alpha=FORGED_ANGLE, beta=FORGED_ANGLE, gamma=0.0, alpha_valid=True,
                   beta_valid=True, gamma_valid=True, alpha_variance=1.234e-4,
                   beta_variance=1.234e-4, gamma_variance=1.234e-4, source=0)
    now = time.time_ns()
    m.header.stamp.sec, m.header.stamp.nanosec = now // 10**9, now % 10**9
    return m


def _node(domain: int, name: str) -> Node:
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    _EXECUTORS.append(executor)         # the node holds its executor by a weak reference only
    return node


def _spin(nodes: List[Node], seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for n in nodes:
            n.executor.spin_once(timeout_sec=0.005)


def _as_msg(data: bytes) -> UInt8MultiArray:
    return UInt8MultiArray(data=array.array('B', data))


def attack(local_domain: int, link_domain: int, count: int = 40) -> Dict[str, object]:
    """Run every attack; returns what was sent and what the raw publishers matched."""
    link = _node(link_domain, 'laptop_link')
    local = _node(local_domain, 'laptop_local')
    captured: List[bytes] = []
    arrived: List[float] = []

    def capture(m: UInt8MultiArray) -> None:
        captured.append(m.data.tobytes())
        arrived.append(time.monotonic())

    for c in channels('angles'):
        link.create_subscription(UInt8MultiArray, c.link_topic, capture, RELIABLE)
    link_pose = link.create_publisher(UInt8MultiArray, 'headchair_link/' + POSE, RELIABLE)
    link_raw = {t: link.create_publisher(HeadAngles, t, RELIABLE)
                for t in (POSE, 'headchair/head')}
    local_raw = {t: local.create_publisher(HeadAngles, t, RELIABLE)
                 for t in (POSE, 'headchair/head')}
    link_cmd = link.create_publisher(Twist, 'cmd_vel', RELIABLE)
    local_cmd = local.create_publisher(Twist, 'cmd_vel', RELIABLE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (len(captured) < count
                                           or link_pose.get_subscription_count() < 1):
        _spin([link, local], 0.1)
    if len(captured) < count:
        raise RuntimeError(f'captured only {len(captured)} link frames in 60 s')
    # Our writer seeing the relay's reader does not mean the reader has matched our writer yet
    # (volatile samples before that are not repaired): give discovery both ways time to settle.
    _spin([link, local], 3.0)
    # Our own subscription would also collect what we send from now on: freeze the capture.
    frozen = captured[-count:]
    victim_kid = frozen[-1][4:12]
    rogue = Signer(secrets.token_bytes(32))
    sent = {'forged': 0, 'unsigned': 0, 'replayed_now': 0, 'replayed_late': 0, 'raw': 0}

    def send(data: bytes, kind: str) -> None:
        link_pose.publish(_as_msg(data))
        sent[kind] += 1
        _spin([link, local], 0.05)

    now = time.monotonic()
    recent = [f for f, t in zip(captured, arrived) if now - t < 0.15]
    for f in recent:                                   # at once: sequence already seen
        link_pose.publish(_as_msg(f))
        sent['replayed_now'] += 1
    pose = serialize_message(forged_pose())
    cmd = serialize_message(Twist())
    for i in range(count):
        send(rogue.sign(POSE, serialize_message(forged_pose()), time.time_ns()), 'forged')
        send(rogue.sign('cmd_vel', cmd, time.time_ns()), 'forged')
        fake = bytearray(sign(b'\0' * 32, Frame(1, 10**9 + i, time.time_ns(), POSE, pose)))
        fake[4:12] = victim_kid                        # the victim's (public) key id
        send(bytes(fake), 'forged')
        tampered = bytearray(frozen[-1 - i])
        tampered[-40] ^= 0x01                          # a payload byte
        send(bytes(tampered), 'forged')
        send(pose, 'unsigned')                         # bare CDR, no frame
        for pub in list(link_raw.values()) + list(local_raw.values()):
            pub.publish(forged_pose())
            sent['raw'] += 1
        twist = Twist()
        twist.linear.x, twist.angular.z = 0.2, 0.5
        link_cmd.publish(twist)
        local_cmd.publish(twist)
        sent['raw'] += 2
    for f in frozen:                                   # seconds later: outside the window
        send(f, 'replayed_late')
    matched = {f'link:{t}': p.get_subscription_count() for t, p in link_raw.items()}
    matched.update({f'local:{t}': p.get_subscription_count() for t, p in local_raw.items()})
    matched['link:cmd_vel'] = link_cmd.get_subscription_count()
    matched['local:cmd_vel'] = local_cmd.get_subscription_count()
    _spin([link, local], 0.5)
    return {'sent': sent, 'captured': len(captured),
            'matched_raw_subscribers': matched, 'victim_key_id': victim_kid.hex()}


def main() -> None:
    """``python -m headchair_link.hosts.intruder LOCAL_DOMAIN LINK_DOMAIN OUT.json [COUNT]``."""
    local_domain, link_domain, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    count = int(sys.argv[4]) if len(sys.argv) > 4 else 40
    result = attack(local_domain, link_domain, count)
    with open(out, 'w') as f:
        json.dump(result, f, indent=1)


if __name__ == '__main__':
    main()
