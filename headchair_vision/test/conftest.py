"""Shared, cached renders of the scripted ground-truth sequences (rendering is the slow part)."""
from __future__ import annotations

import functools
from typing import List, Tuple

import cv2
import numpy as np
import pytest

from headchair_vision.core.pipeline import FrameProcessor, FrameResult, ProcessorConfig
from headchair_vision.core.render import RenderConfig, eyes_in_frame
from headchair_vision.core.sequences import FramePose, render_sequence, sequence

# One OpenCV thread: the suite shares 2 cores with other runs; threads only add contention.
cv2.setNumThreads(1)


@functools.lru_cache(maxsize=16)
def rendered(name: str, **cfg) -> Tuple[RenderConfig, List[Tuple[FramePose, np.ndarray]]]:
    """(config, [(ground truth, frame)]) of a named sequence, rendered once per session."""
    config = RenderConfig(**cfg)
    return config, list(render_sequence(config, sequence(name)))


@functools.lru_cache(maxsize=16)
def processed(name: str, localizer: str = 'auto',
              **cfg) -> Tuple[RenderConfig, List[Tuple[FramePose, FrameResult]]]:
    """Run a fresh FrameProcessor (auto-calibrating) over a cached render."""
    config, frames = rendered(name, **cfg)
    proc = FrameProcessor(ProcessorConfig(localizer=localizer))
    return config, [(fp, proc.process(img, fp.t, config.camera_matrix)) for fp, img in frames]


def yaw_errors(config: RenderConfig, results) -> Tuple[np.ndarray, int, int]:
    """|β_p - β| (deg) on valid frames after calibration, valid count, visible count."""
    errs, visible, valid = [], 0, 0
    calibrated = False
    for fp, res in results:
        calibrated = calibrated or res.calibrated
        if not calibrated or not eyes_in_frame(config, fp.pose):
            continue
        visible += 1
        if res.valid:
            valid += 1
            errs.append(abs(np.degrees(res.beta_p) - fp.pose.yaw_deg))
    return np.array(errs), valid, visible


class Renders:
    """Access to the cached renders for tests (conftest helpers cannot be imported by name)."""

    rendered = staticmethod(rendered)
    processed = staticmethod(processed)
    yaw_errors = staticmethod(yaw_errors)


@pytest.fixture(scope='session')
def renders() -> Renders:
    """Cached rendered sequences and pipeline runs."""
    return Renders()


@pytest.fixture(scope='session')
def frontal() -> Tuple[RenderConfig, np.ndarray]:
    """A neutral frontal frame on the default cluttered background."""
    config, frames = rendered('face_loss')
    return config, frames[0][1]
