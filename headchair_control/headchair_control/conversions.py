"""Message <-> core-type helpers for headchair_control (free functions that fail loudly)."""
from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion, Twist, TwistStamped
from headchair_msgs.msg import ControlStatus, HeadAngles

from headchair_control.core import GateState


MAX_HEAD_ANGLE = math.pi / 2.0  # rad: no head turns or tilts further; beyond it is a fault


def head_angles(msg: HeadAngles) -> Tuple[float, float, bool]:
    """(alpha, beta, valid) of a fused head pose.

    Valid needs both flags and finite values no larger than a head can turn (|angle| <= pi/2).
    """
    valid = bool(msg.alpha_valid and msg.beta_valid and abs(msg.alpha) <= MAX_HEAD_ANGLE
                 and abs(msg.beta) <= MAX_HEAD_ANGLE)
    return float(msg.alpha), float(msg.beta), valid


def yaw(q: Quaternion) -> float:
    """Heading psi (rad, REP 103) of an orientation quaternion (NaN if the quaternion is NaN)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def twist(u: float, omega: float) -> Twist:
    """Planar velocity command: linear.x = u (m/s), angular.z = omega (rad/s)."""
    msg = Twist()
    msg.linear.x, msg.angular.z = float(u), float(omega)
    return msg


def twist_stamped(u: float, omega: float, stamp: Time, frame_id: str) -> TwistStamped:
    """Stamped command; ``stamp`` is the camera-frame stamp behind it (end-to-end latency)."""
    msg = TwistStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.twist = twist(u, omega)
    return msg


def control_status(now: Time, state: GateState, reason: str, calibrated: bool, enabled: bool,
                   estop: bool, source: Time, u: float, omega: float,
                   active_since: Optional[float] = None, activation: int = 0) -> ControlStatus:
    """Fill a ControlStatus (state numbers are shared with GateState; active_since in s)."""
    msg = ControlStatus()
    if active_since is not None:
        ns = int(round(active_since * 1e9))
        msg.active_since = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    msg.activation = int(activation)
    msg.header.stamp = now
    msg.state, msg.reason = int(state), reason
    msg.calibrated, msg.enabled, msg.estop = calibrated, enabled, estop
    msg.source_stamp = source
    msg.linear_velocity, msg.angular_velocity = float(u), float(omega)
    return msg


_LEVELS = {GateState.ACTIVE: DiagnosticStatus.OK, GateState.WAIT_NEUTRAL: DiagnosticStatus.OK,
           GateState.DISABLED: DiagnosticStatus.OK, GateState.UNCALIBRATED: DiagnosticStatus.WARN,
           GateState.STOPPING: DiagnosticStatus.WARN, GateState.ESTOP: DiagnosticStatus.ERROR}


def diagnostics(now: Time, name: str, hardware_id: str, state: GateState, reason: str,
                values: Dict[str, str], error: bool = False) -> DiagnosticArray:
    """One-status DiagnosticArray: level from the state (or ERROR), message = the reason."""
    status = DiagnosticStatus(name=name, hardware_id=hardware_id, message=reason)
    status.level = DiagnosticStatus.ERROR if error else _LEVELS[state]
    status.values = [KeyValue(key='state', value=state.name)] + [
        KeyValue(key=k, value=v) for k, v in values.items()]
    arr = DiagnosticArray()
    arr.header.stamp = now
    arr.status = [status]
    return arr
