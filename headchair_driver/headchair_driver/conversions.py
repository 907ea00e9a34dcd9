"""headchair_driver core values to ROS messages (and back for /cmd_vel)."""
from __future__ import annotations

import math
from typing import Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped, Twist
from headchair_msgs.msg import ChairState
from nav_msgs.msg import Odometry as OdometryMsg
from tf2_msgs.msg import TFMessage

from headchair_driver.core import LinkSnapshot, LinkState

LINK_STATE = {LinkState.DISCONNECTED: ChairState.LINK_DISCONNECTED,
              LinkState.HANDSHAKING: ChairState.LINK_CONNECTING,
              LinkState.CONNECTED: ChairState.LINK_CONNECTED}


def twist_to_command(msg: Twist) -> Tuple[float, float]:
    """(u m/s, omega rad/s) of a /cmd_vel; only linear.x and angular.z move a wheelchair."""
    return float(msg.linear.x), float(msg.angular.z)


def chair_state_msg(stamp: Time, u: float, omega: float, link_state: int,
                    faults: int) -> ChairState:
    msg = ChairState()
    msg.header.stamp = stamp
    msg.header.frame_id = 'base_link'
    msg.linear_velocity, msg.angular_velocity = float(u), float(omega)
    msg.link_state, msg.fault_flags = link_state, faults
    return msg


#: Variances of a chair's odometry, (x and y m², yaw rad², u (m/s)², omega (rad/s)²): nominal
#: values (σ 5 cm, 0.05 rad, 0.01 m/s, 0.02 rad/s), to be identified on each real chair.
ODOM_VARIANCE = (0.05 ** 2, 0.05 ** 2, 0.01 ** 2, 0.02 ** 2)
#: Variance of what a wheelchair on the floor cannot do (z, roll, pitch; sideways and vertical
#: speed, roll and pitch rates): known to be zero, so nearly certain, never "unknown".
_PLANAR = 1e-9


def odometry_msg(stamp: Time, x: float, y: float, yaw: float, u: float, omega: float,
                 frame_id: str = 'odom', child_frame_id: str = 'base_link',
                 variance: Tuple[float, float, float, float] = ODOM_VARIANCE) -> OdometryMsg:
    """nav_msgs/Odometry of a planar pose (m, m, rad as a z-rotation quaternion) and body twist.

    Both 6x6 covariances (row-major x, y, z, rot x, rot y, rot z) are diagonal: ``variance``
    on the planar terms, a tiny value on the terms the floor constrains.
    """
    msg = OdometryMsg()
    msg.header.stamp = stamp
    msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    msg.pose.pose.orientation.z = math.sin(0.5 * yaw)
    msg.pose.pose.orientation.w = math.cos(0.5 * yaw)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(u), float(omega)
    v_xy, v_yaw, v_u, v_omega = (float(v) for v in variance)
    msg.pose.covariance = _diagonal(v_xy, v_xy, _PLANAR, _PLANAR, _PLANAR, v_yaw)
    msg.twist.covariance = _diagonal(v_u, _PLANAR, _PLANAR, _PLANAR, _PLANAR, v_omega)
    return msg


def _diagonal(*values: float) -> list:
    cov = [0.0] * 36
    for i, v in enumerate(values):
        cov[7 * i] = v
    return cov


def odom_transform(odom: OdometryMsg) -> TFMessage:
    """The odometry's pose as the ``frame_id -> child_frame_id`` transform for tf, same stamp."""
    tf = TransformStamped()
    tf.header = odom.header
    tf.child_frame_id = odom.child_frame_id
    p = odom.pose.pose
    tf.transform.translation.x, tf.transform.translation.y = p.position.x, p.position.y
    tf.transform.rotation = p.orientation
    return TFMessage(transforms=[tf])


def diagnostic_status(snap: LinkSnapshot, port: str) -> DiagnosticStatus:
    """One DiagnosticStatus with every link counter, for /diagnostics."""
    st = DiagnosticStatus()
    st.name, st.hardware_id = 'headchair_driver: serial link', port
    if snap.state is LinkState.CONNECTED:
        errors = bool(snap.faults & ChairState.FAULT_PROTOCOL)
        st.level = DiagnosticStatus.WARN if errors else DiagnosticStatus.OK
        st.message = 'connected, protocol errors in the last second' if errors else 'connected'
    else:
        st.level = DiagnosticStatus.ERROR
        st.message = f'{snap.state.name.lower()}: {snap.last_error or "waiting for the chair"}'
    s = snap.stats
    values = {'link_state': snap.state.name, 'fault_flags': snap.faults, 'frames': s.frames,
              'bytes_skipped': s.bytes_skipped, 'crc_errors': s.crc_errors,
              'malformed_frames': s.malformed, 'decode_errors': snap.decode_errors,
              'sequence_gaps': snap.seq_gaps, 'reconnects': snap.reconnects,
              'commands_sent': snap.commands_sent,
              'chair_protocol': '.'.join(map(str, snap.chair_version or ())) or 'unknown',
              'last_error': snap.last_error}
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return st
