"""Two complete graphs in two namespaces on one ROS domain: no message crosses between them.

Each graph.sh run starts the whole graph (camera to sim_node) under its namespace. Every topic,
service and node must resolve there: the fused pose of one graph carries only its own camera's
stamps, nothing is published on the root names, and every endpoint of a namespaced topic belongs
to a node of that namespace.
"""
from __future__ import annotations

import os
import pathlib
import signal
import subprocess
from collections import defaultdict

ROOT = pathlib.Path(__file__).resolve().parents[1]
GRAPH = ROOT / 'scripts' / 'graph.sh'
NODES = {'camera_node', 'vision_node', 'fusion_node', 'kinematic_node', 'dynamic_node', 'sim_node'}
SHARED = {'/rosout', '/parameter_events'}   # every node's, in every namespace


def _graph(ns: str, log_dir: pathlib.Path) -> subprocess.Popen:
    return subprocess.Popen(
        ['bash', str(GRAPH), '--domain', os.environ['ROS_DOMAIN_ID'], '--namespace', ns,
         '--chair', 'sim', '--log-dir', str(log_dir),
         '--node-args', 'camera_node=-p source:=render -p loop:=true'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True)


def test_two_namespaced_graphs_on_one_domain_exchange_nothing(spinner, tmp_path) -> None:
    """Both graphs flow; root topics stay silent; each fused pose comes from its own camera."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import Image

    from headchair_common.qos import command_qos, image_qos
    from headchair_common.stamps import stamp_to_seconds
    from headchair_msgs.msg import HeadAngles

    probe = spinner.add(Node('namespace_probe', context=spinner.context))
    stamps = defaultdict(list)

    def keep(topic: str, msg_type, qos) -> None:
        probe.create_subscription(
            msg_type, topic,
            lambda m: stamps[topic].append(
                stamp_to_seconds(m.header.stamp) if hasattr(m, 'header') else 0.0), qos)

    for prefix in ('/ns_a', '/ns_b', ''):
        keep(f'{prefix}/camera/image_raw', Image, image_qos())
        keep(f'{prefix}/headchair/head', HeadAngles, command_qos())
        keep(f'{prefix}/odom', Odometry, command_qos())
        keep(f'{prefix}/cmd_vel', Twist, command_qos())
    logs = {ns: tmp_path / ns for ns in ('ns_a', 'ns_b')}
    procs = {ns: _graph(ns, d) for ns, d in logs.items()}

    def flowing() -> bool:
        return all(len(stamps[f'/{ns}/{t}']) >= 20
                   for ns in logs for t in ('headchair/head', 'odom', 'camera/image_raw'))

    try:
        ok = spinner.spin_until(flowing, 90.0)
        assert ok, f'graphs did not flow: { {k: len(v) for k, v in stamps.items()} }; logs: ' + \
            ' | '.join(f'{p.parent.name}/{p.name}: {p.read_text()[-200:]}'
                       for d in logs.values() for p in sorted(d.glob('*.log')))
        # Node names arrive on their own discovery topic, after the data can already flow (a CI
        # run saw /ns_b/headchair/head flowing while vision_node was not listed yet): wait.

        def missing(names: set) -> dict:
            return {ns: {n for n in NODES if (n, f'/{ns}') not in names} for ns in logs}

        spinner.spin_until(
            lambda: not any(missing(set(probe.get_node_names_and_namespaces())).values()), 10.0)
        names = set(probe.get_node_names_and_namespaces())
        for ns, gone in missing(names).items():
            assert not gone, f'{gone} not running in /{ns}; logs: ' + ' | '.join(
                f'{p.name}: {p.read_text()[-300:]}' for p in sorted(logs[ns].glob('*.log'))
                if p.stem in gone)
        assert not [n for n, space in names if n in NODES and space == '/'], \
            'a graph node runs in the root namespace'
        spinner.spin_for(1.0)

        for topic in ('/camera/image_raw', '/headchair/head', '/odom', '/cmd_vel'):
            assert not stamps[topic], f'{len(stamps[topic])} messages on the root name {topic}'
        for ns, other in (('ns_a', 'ns_b'), ('ns_b', 'ns_a')):
            own = set(stamps[f'/{ns}/camera/image_raw'])
            foreign = set(stamps[f'/{other}/camera/image_raw'])
            heads = set(stamps[f'/{ns}/headchair/head'])
            assert heads & own, f"/{ns}/headchair/head carries none of its camera's stamps"
            assert not heads & foreign, f"/{ns}/headchair/head carries /{other}'s camera stamps"

        for topic, _ in probe.get_topic_names_and_types():
            if topic in SHARED:
                continue
            space = '/' + topic.split('/')[1]
            endpoints = (probe.get_publishers_info_by_topic(topic)
                         + probe.get_subscriptions_info_by_topic(topic))
            crossing = [f'{e.node_namespace}/{e.node_name}' for e in endpoints
                        if e.node_name != 'namespace_probe' and e.node_namespace != space]
            assert not crossing, f'{topic} is used by nodes of another namespace: {crossing}'
    finally:
        for p in procs.values():
            p.send_signal(signal.SIGTERM)
        rcs = {ns: p.wait(timeout=60) for ns, p in procs.items()}
    assert rcs == {'ns_a': 0, 'ns_b': 0}
