"""What crosses the link, per split, and how: an allow-list, so a peer can add nothing.

``angles`` (the default split) runs vision next to the camera: only the head angles, the face
features, vision's calibration (latched) and a heartbeat cross, and the chair computer's request
to calibrate vision crosses back (core.remote_call). ``images`` runs vision on the chair
computer: the JPEG stream and the camera intrinsics cross instead. The vision computer sends,
the chair computer receives; the chair computer sends nothing but its own heartbeat and that
request back.
"""
from __future__ import annotations

import dataclasses
from typing import Dict, Tuple

HEARTBEAT = 'headchair_link/heartbeat'
LINK_PREFIX = 'headchair_link/'


@dataclasses.dataclass(frozen=True)
class Channel:
    """A local topic relayed across the link; ``reliable`` picks the QoS at both ends.

    A ``latched`` topic (transient local at both ends) is sent again every second, so a chair
    computer that starts later still gets it.
    """

    topic: str
    msg_type: str
    reliable: bool
    depth: int
    latched: bool = False

    @property
    def link_topic(self) -> str:
        """The topic on the link domain: prefixed, and typed as raw bytes."""
        return LINK_PREFIX + self.topic


_ANGLES = (Channel('headchair/pose/homography', 'headchair_msgs/msg/HeadAngles', True, 10),
           Channel('headchair/pose/flow', 'headchair_msgs/msg/HeadAngles', True, 10),
           Channel('headchair/features', 'headchair_msgs/msg/FaceFeatures', True, 10),
           Channel('headchair/vision/calibration', 'headchair_msgs/msg/VisionCalibration', True,
                   1, latched=True))
_IMAGES = (Channel('camera/image_raw/compressed', 'sensor_msgs/msg/CompressedImage', False, 2),
           Channel('camera/camera_info', 'sensor_msgs/msg/CameraInfo', False, 2))
SPLITS: Dict[str, Tuple[Channel, ...]] = {'angles': _ANGLES, 'images': _IMAGES}
ROLES = ('vision', 'chair')


def channels(split: str) -> Tuple[Channel, ...]:
    """The channels of one split, ValueError for an unknown one."""
    try:
        return SPLITS[split]
    except KeyError:
        raise ValueError(f"split must be one of {sorted(SPLITS)}, got '{split}'") from None
