"""What a FaceFeatures message says about the eyes, read the same way by every consumer."""
from __future__ import annotations

from headchair_msgs.msg import EyeState, FaceFeatures

__all__ = ['measured_eyes']


def measured_eyes(msg: FaceFeatures) -> int:
    """Eyes vision measured (not predicted) in this frame: 0-2, 0 without a face."""
    if not msg.face_found:
        return 0
    return (msg.right_eye.state, msg.left_eye.state).count(EyeState.STATE_MEASURED)
