"""Frame sources, intrinsics and camera-info YAML (camera_node's and headchair_estimate's input)."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from headchair_vision.core.errors import SourceError
from headchair_vision.core.render import RenderConfig, render_frame
from headchair_vision.core.sources import (FolderSource, Intrinsics, RenderedSource,
                                           VideoFileSource, load_camera_info_yaml, open_source)


def test_default_intrinsics_and_scaling():
    """Focal 0 -> 0.9375 x width (300 px at 320); a 640x480 calibration scales to 320x240."""
    i = Intrinsics.from_focal(320, 240)
    assert i.k[0, 0] == 300.0 and (i.k[0, 2], i.k[1, 2]) == (160.0, 120.0)
    j = Intrinsics.from_focal(640, 480, 610.0, 330.0, 250.0).scaled_to(320, 240)
    assert j.k[0, 0] == pytest.approx(305.0) and j.k[0, 2] == pytest.approx(165.0)


def test_camera_info_yaml(tmp_path):
    """ROS camera_calibration YAML is read; missing fields and bad files are SourceErrors."""
    good = tmp_path / 'c.yaml'
    good.write_text('image_width: 640\nimage_height: 480\n'
                    'camera_matrix: {rows: 3, cols: 3, data: [600, 0, 320, 0, 601, 240, 0, 0, 1]}\n'
                    'distortion_model: plumb_bob\n'
                    'distortion_coefficients: {rows: 1, cols: 5, data: [0.1, 0, 0, 0, 0]}\n')
    i = load_camera_info_yaml(str(good))
    assert i.k[1, 1] == 601 and i.d[0] == 0.1 and (i.width, i.height) == (640, 480)
    bad = tmp_path / 'b.yaml'
    bad.write_text('image_width: 640\n')
    with pytest.raises(SourceError, match='lacks'):
        load_camera_info_yaml(str(bad))
    with pytest.raises(SourceError, match='cannot read'):
        load_camera_info_yaml(str(tmp_path / 'none.yaml'))


def test_video_and_folder_sources_end_or_loop(tmp_path):
    """Files end with None unless looped; unreadable images in a folder are skipped."""
    w = cv2.VideoWriter(str(tmp_path / 'v.avi'), cv2.VideoWriter_fourcc(*'MJPG'), 30, (32, 24))
    for i in range(3):
        w.write(np.full((24, 32, 3), 50 * i, np.uint8))
    w.release()
    v = VideoFileSource(str(tmp_path / 'v.avi'))
    assert [v.read() is not None for _ in range(4)] == [True, True, True, False]
    looped = VideoFileSource(str(tmp_path / 'v.avi'), loop=True)
    assert all(looped.read() is not None for _ in range(7))
    folder = tmp_path / 'imgs'
    folder.mkdir()
    cv2.imwrite(str(folder / 'a.png'), np.zeros((8, 8, 3), np.uint8))
    (folder / 'b.png').write_bytes(b'broken')
    f = FolderSource(str(folder))
    assert f.read().shape == (8, 8, 3) and f.read() is None and f.skipped == [str(folder / 'b.png')]
    with pytest.raises(SourceError, match='holds no'):
        FolderSource(str(_empty(tmp_path)))


def _empty(tmp_path):
    d = tmp_path / 'empty'
    d.mkdir()
    return d


def test_the_rendered_drive_is_its_script_plus_fresh_sensor_noise():
    """Each frame is the clean render of its scripted pose plus ~2 grey levels of noise.

    Two frames of a held pose are never bit-identical (as from a real camera: fusion reads an
    angle repeated bit-identically as a frozen source).
    """
    src = RenderedSource('static_quick', RenderConfig(noise_sigma=2.0))
    frames = [src.read().astype(np.float32) for _ in range(4)]
    for fp, frame in zip(src.poses, frames):
        clean = render_frame(RenderConfig(), fp.pose, fp.frame).astype(np.float32)
        assert abs(float(np.mean(frame - clean))) < 0.1
        assert 1.6 < float(np.std(frame - clean)) < 2.4
    assert src.poses[0].pose == src.poses[1].pose
    assert 2.4 < float(np.std(frames[1] - frames[0])) < 3.3


def test_rendered_source_and_dispatch(tmp_path):
    """source=render walks the named sequence; paths dispatch by kind; bad devices fail clearly."""
    r = open_source('render', sequence_name='face_loss')
    assert isinstance(r, RenderedSource)
    n = 0
    while r.read() is not None:
        n += 1
    assert n == len(RenderedSource('face_loss').poses)
    with pytest.raises(SourceError, match='does not exist'):
        open_source('/dev/video99')
    from headchair_vision.core.errors import VisionError
    with pytest.raises(VisionError, match='unknown sequence'):
        open_source('render', sequence_name='nope')
