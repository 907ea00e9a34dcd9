"""The pose-file camera source: the head the fault-injection suite steers through a text file."""
from __future__ import annotations

import os

import numpy as np
import pytest

from headchair_vision.core.errors import SourceError
from headchair_vision.core.pose_file import PoseFileSource, parse_pose
from headchair_vision.core.render import NOISE_FRAMES, Pose, RenderConfig, render_frame


def _write(path, text: str, ns: int) -> None:
    path.write_text(text)
    os.utime(path, ns=(ns, ns))   # a new mtime: the source reads the file again


def test_a_held_pose_is_the_render_plus_fresh_sensor_noise(tmp_path):
    path = tmp_path / 'head.pose'
    _write(path, '15 0 1 0\n', 1)
    cfg = RenderConfig(noise_sigma=2.0)
    src = PoseFileSource(str(path), 30.0, cfg)
    frames = [src.read().astype(np.float32) for _ in range(3)]
    clean = render_frame(RenderConfig(), Pose(yaw_deg=15.0)).astype(np.float32)
    for f in frames:       # the head where the file puts it: only noise from the clean render
        assert abs(float(np.mean(f - clean))) < 0.1
        assert 1.6 < float(np.std(f - clean)) < 2.4
    step = frames[1] - frames[0]   # noise is new every frame, not one frozen picture
    assert 2.4 < float(np.std(step)) < 3.3


def test_a_new_pose_in_the_file_is_rendered_at_once(tmp_path):
    path = tmp_path / 'head.pose'
    _write(path, '0 0\n', 1)
    src = PoseFileSource(str(path), 30.0, RenderConfig())
    assert np.array_equal(src.read(), render_frame(RenderConfig(), Pose()))
    _write(path, '10 -5 1 1\n', 2)
    moved = Pose(yaw_deg=10.0, pitch_deg=-5.0, eyes_closed=True)
    assert np.array_equal(src.read(), render_frame(RenderConfig(), moved))
    assert src.pose == moved


def test_the_noise_bank_repeats_only_after_its_length(tmp_path):
    path = tmp_path / 'head.pose'
    _write(path, '0 0\n', 1)
    src = PoseFileSource(str(path), 30.0, RenderConfig(noise_sigma=2.0))
    frames = [src.read() for _ in range(NOISE_FRAMES + 1)]
    assert not any(np.array_equal(frames[0], f) for f in frames[1:NOISE_FRAMES])
    assert np.array_equal(frames[0], frames[NOISE_FRAMES])


def test_a_bad_pose_file_is_a_source_error(tmp_path):
    path = tmp_path / 'head.pose'
    _write(path, 'left\n', 1)
    with pytest.raises(SourceError, match='head.pose'):
        PoseFileSource(str(path))
    with pytest.raises(ValueError):
        parse_pose('1 2 3 4 5')
