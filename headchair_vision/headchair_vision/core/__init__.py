"""Pure-Python vision core of headchair (no rclpy): renderer, face/eye pipeline, β_p estimators."""
from .calibration import Calibration, NeutralCollector, default_templates
from .errors import FrameError, SourceError, VisionError
from .haar import HaarFaceLocalizer
from .homography import YawEstimator, YawResult, beta_paper, eq20_system, head_rotation
from .inputs import OfflineFrame, read_input
from .pipeline import (LOCALIZER_HAAR, LOCALIZER_NONE, LOCALIZER_SKIN, FrameProcessor,
                       FrameResult, ProcessorConfig)
from .render import Pose, RenderConfig, render_frame, true_eye_pixels
from .sequences import FramePose, Keyframe, driving_script, render_sequence, sample, sequence
from .sources import FrameSource, Intrinsics, load_camera_info_yaml, open_source
from .tracking import EyeKalman, EyeStatus

__all__ = [
    'Calibration', 'EyeKalman', 'EyeStatus', 'FramePose', 'FrameError', 'FrameProcessor',
    'FrameResult', 'FrameSource', 'HaarFaceLocalizer', 'Intrinsics', 'Keyframe',
    'LOCALIZER_HAAR', 'LOCALIZER_NONE', 'LOCALIZER_SKIN', 'NeutralCollector', 'OfflineFrame',
    'Pose', 'ProcessorConfig', 'RenderConfig', 'SourceError', 'VisionError', 'YawEstimator',
    'YawResult', 'beta_paper', 'default_templates', 'driving_script', 'eq20_system',
    'head_rotation', 'load_camera_info_yaml', 'open_source', 'read_input', 'render_frame',
    'render_sequence', 'sample', 'sequence', 'true_eye_pixels',
]
