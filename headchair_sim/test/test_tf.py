"""odom -> base_link on /tf from sim_node and driver_node, and filled Odometry covariances.

RViz and Foxglove place the chair from /tf (tf2_msgs/TFMessage); every /odom pose must appear
there as the same transform with the same stamp, under the real tf2_msgs type (same type hash).
"""
from __future__ import annotations

import json
import pathlib

from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage

from headchair_common.qos import command_qos, tf_qos
from headchair_driver.driver_node import DriverNode
from headchair_sim.sim_node import SimNode

TF_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'  # Jazzy's


def _key(stamp) -> tuple:
    return stamp.sec, stamp.nanosec


def _check_tf_follows_odom(spinner, probe, collector_factory) -> None:
    odom, tf = collector_factory(), collector_factory()
    probe.create_subscription(Odometry, '/odom', odom, command_qos())
    probe.create_subscription(TFMessage, '/tf', tf, tf_qos())
    probe.command = (0.4, 0.5)
    assert spinner.spin_until(lambda: len(odom) >= 40 and odom.last.pose.pose.position.x > 0.05
                              and len(tf) >= 40, 10.0), (len(odom), len(tf))
    spinner.spin_for(0.2)
    transforms = {}
    for msg in tf.msgs:
        assert len(msg.transforms) == 1
        t = msg.transforms[0]
        assert (t.header.frame_id, t.child_frame_id) == ('odom', 'base_link')
        transforms[_key(t.header.stamp)] = t.transform
    matched = 0
    for o in odom.msgs:
        t = transforms.get(_key(o.header.stamp))
        if t is None:
            continue
        matched += 1
        p = o.pose.pose
        assert (t.translation.x, t.translation.y, t.translation.z) == (
            p.position.x, p.position.y, 0.0)
        assert (t.rotation.z, t.rotation.w) == (p.orientation.z, p.orientation.w)
    assert matched >= 0.9 * len(odom.msgs), f'{matched} of {len(odom.msgs)} poses on /tf'
    last = odom.last
    pose_var = [last.pose.covariance[7 * i] for i in range(6)]
    twist_var = [last.twist.covariance[7 * i] for i in range(6)]
    assert all(v > 1e-6 for v in (pose_var[0], pose_var[1], pose_var[5], twist_var[0],
                                  twist_var[5])), (pose_var, twist_var)
    assert all(0 < v < 1e-6 for v in pose_var[2:5] + twist_var[1:5]), 'planar terms'
    assert sum(abs(c) for i, c in enumerate(last.pose.covariance) if i % 7) == 0.0
    info = probe.get_publishers_info_by_topic('/tf')
    assert info and all(i.topic_type == 'tf2_msgs/msg/TFMessage' for i in info)
    hashes = {str(i.topic_type_hash) for i in info}
    assert all(TF_HASH in h for h in hashes), hashes


def test_sim_node_broadcasts_odom_to_base_link(spinner, cmd_source, collector_factory) -> None:
    """sim_node: each /odom pose is on /tf with its stamp; twist variance from velocity_noise."""
    spinner.add(SimNode(context=spinner.context, parameter_overrides=[
        Parameter('velocity_noise', value=[0.02, 0.03])]))
    _check_tf_follows_odom(spinner, cmd_source, collector_factory)


def test_driver_node_broadcasts_odom_to_base_link(spinner, emulator, chair_link, cmd_source,
                                                  collector_factory) -> None:
    """driver_node over the emulator's pty: the same transform for every odometry update."""
    spinner.add(DriverNode(context=spinner.context, parameter_overrides=[
        Parameter('port', value=chair_link)]))
    _check_tf_follows_odom(spinner, cmd_source, collector_factory)


def test_installed_tf2_msgs_has_the_real_type_hash() -> None:
    """The venv's tf2_msgs (built from its .msg) hashes as Jazzy's tf2_msgs/msg/TFMessage."""
    import tf2_msgs
    from rosbags.typesys import Stores, get_typestore

    # <prefix>/lib/pythonX.Y/site-packages/tf2_msgs -> <prefix>/share/tf2_msgs (venv or native).
    share = (pathlib.Path(tf2_msgs.__file__).resolve().parents[4] / 'share' / 'tf2_msgs' / 'msg'
             / 'TFMessage.json')
    got = json.loads(share.read_text())['type_hashes'][0]
    assert got == {'type_name': 'tf2_msgs/msg/TFMessage', 'hash_string': TF_HASH}
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01('tf2_msgs/msg/TFMessage') == TF_HASH
