"""QoS profiles of the project contract (built fresh, never shared presets modified in place)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def command_qos() -> QoSProfile:
    """Angle and command topics: RELIABLE, KEEP_LAST 10."""
    return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def latched_qos() -> QoSProfile:
    """State late joiners must see (/headchair/estop, status): TRANSIENT_LOCAL, RELIABLE, 1."""
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
