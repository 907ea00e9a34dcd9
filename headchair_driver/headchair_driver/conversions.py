"""headchair_driver core values to ROS messages (and back for /cmd_vel)."""
from __future__ import annotations

import math
from typing import Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from headchair_msgs.msg import ChairState
from nav_msgs.msg import Odometry as OdometryMsg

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


def odometry_msg(stamp: Time, x: float, y: float, yaw: float, u: float, omega: float,
                 frame_id: str = 'odom', child_frame_id: str = 'base_link') -> OdometryMsg:
    """nav_msgs/Odometry of a planar pose (m, m, rad as a z-rotation quaternion) and body twist."""
    msg = OdometryMsg()
    msg.header.stamp = stamp
    msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    msg.pose.pose.orientation.z = math.sin(0.5 * yaw)
    msg.pose.pose.orientation.w = math.cos(0.5 * yaw)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(u), float(omega)
    return msg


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

