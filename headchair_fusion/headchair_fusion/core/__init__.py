"""Pure fusion core of headchair_fusion (no rclpy): variance recursions, the decentralized
Kalman filter per angle, stamp pairing and the head-pose fusion used by fusion_node and by
headchair_estimate in-process."""
from headchair_fusion.core.dkf import AngleFusion, AngleFusionConfig, FusedAngle, SourceConfig
from headchair_fusion.core.errors import ConfigError, FusionError
from headchair_fusion.core.head_fusion import (
    FLOW, HOMOGRAPHY, FusedHead, HeadFusion, HeadFusionConfig, HeadSample)
from headchair_fusion.core.pairing import StampPairer
from headchair_fusion.core.variance import (
    InnovationVariance, SecondMomentVariance, VarianceMode, make_variance)

__all__ = [
    'AngleFusion', 'AngleFusionConfig', 'FusedAngle', 'SourceConfig', 'ConfigError',
    'FusionError', 'FLOW', 'HOMOGRAPHY', 'FusedHead', 'HeadFusion', 'HeadFusionConfig',
    'HeadSample', 'StampPairer', 'InnovationVariance', 'SecondMomentVariance', 'VarianceMode',
    'make_variance',
]
