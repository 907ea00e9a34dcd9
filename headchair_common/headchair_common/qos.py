"""QoS of every topic in the project's contract, defined once.

Each call builds a fresh profile (a shared preset modified in place would change every user of
it). Publishers and subscribers of one topic take the same function, so they always match.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['command_qos', 'image_qos', 'latched_qos', 'newest_image_qos', 'tf_qos']


def command_qos() -> QoSProfile:
    """Angles, commands, odometry, chair state, diagnostics: RELIABLE, KEEP_LAST 10.

    A lost command or angle is a lost safety decision, so every sample is delivered; 10 covers a
    short stall of the receiver without unbounded queueing.
    """
    return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def latched_qos() -> QoSProfile:
    """State a late joiner must see (estop, gate status): TRANSIENT_LOCAL, RELIABLE, depth 1.

    A chair started after the E-stop was pressed still receives the stop.
    """
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def image_qos() -> QoSProfile:
    """camera/image_raw and camera/camera_info as published: RELIABLE, KEEP_LAST 5.

    Recorded and replayed frames must all arrive (the recorder and replay tests count them).
    """
    return QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def newest_image_qos() -> QoSProfile:
    """What vision_node subscribes to frames with: BEST_EFFORT, KEEP_LAST 1.

    Matches the reliable publisher; a late frame is worth less than the next one, so vision never
    works through a backlog.
    """
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.BEST_EFFORT)


def tf_qos() -> QoSProfile:
    """tf (tf2_msgs/TFMessage): RELIABLE, VOLATILE, KEEP_LAST 100, as tf2_ros broadcasts it."""
    return QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
