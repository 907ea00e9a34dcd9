"""headchair_estimate on a video, an image folder and rosbag2 bags (raw and compressed)."""
from __future__ import annotations

import csv
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from headchair_vision.core.render import eyes_in_frame
from headchair_vision.core.sequences import write_sequence
from headchair_vision.estimate import COLUMNS, load_params, main

N = 75          # 2.5 s of the face_loss sequence: 1 s face, 1 s none, back turning to 10°


def _check(path, cfg, truth, tol=2.0):
    rows = list(csv.DictReader(open(path)))
    assert tuple(rows[0].keys()) == COLUMNS
    assert len(rows) == len(truth)
    errs: dict = {'beta_p_deg': [], 'beta_deg': [], 'beta_f_deg': [], 'alpha_deg': []}
    gone = 0
    for row, fp in zip(rows, truth):
        b = float(row['beta_p_deg'])
        if not eyes_in_frame(cfg, fp.pose):
            assert np.isnan(b) and row['face_detected'] == '0' and row['eyes_detected'] == '0'
            assert row['beta_f_deg'] == 'nan'
            gone += 1
            if gone > 6:                               # fusion bridges at most 0.2 s
                assert row['beta_deg'] == 'nan' and row['alpha_deg'] == 'nan'
            continue
        gone = 0
        assert row['face_detected'] == '1'
        for col, want in (('beta_p_deg', fp.pose.yaw_deg), ('beta_deg', fp.pose.yaw_deg),
                          ('beta_f_deg', fp.pose.yaw_deg), ('alpha_deg', fp.pose.pitch_deg)):
            if np.isfinite(float(row[col])):
                errs[col].append(abs(float(row[col]) - want))
    visible = sum(eyes_in_frame(cfg, fp.pose) for fp in truth)
    for col, e in errs.items():
        assert len(e) >= 0.95 * visible, col         # two-pass calibration: estimates from frame 0
        assert np.mean(e) <= 1.0 and np.max(e) <= tol, col
    return rows


def test_video(tmp_path, renders):
    """An MJPG video: one row per frame, β_p vs truth, progress bar on stderr, exit 0."""
    cfg, frames = renders.rendered('face_loss')
    truth = [fp for fp, _ in frames[:N]]
    write_sequence(cfg, truth, tmp_path / 'v.avi', tmp_path / 'gt.csv')
    out = tmp_path / 'out.csv'
    exe = os.path.join(os.path.dirname(sys.executable), 'headchair_estimate')
    proc = subprocess.run([exe, str(tmp_path / 'v.avi'), '--csv', str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f'{N}/{N} [' in proc.stderr and 'frames/s' in proc.stderr
    rows = _check(out, cfg, truth)
    assert float(rows[1]['stamp_s']) == pytest.approx(1 / 30, abs=1e-3)


def test_folder_with_intrinsics_and_params(tmp_path, renders):
    """A PNG folder with --focal-px/--cx/--cy and a ROS-layout --params file."""
    cfg, frames = renders.rendered('face_loss')
    truth = [fp for fp, _ in frames[:N]]
    for fp, img in frames[:N]:
        cv2.imwrite(str(tmp_path / f'f{fp.frame:04d}.png'), img)
    (tmp_path / 'notes.txt').write_text('not an image')
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters:\n    localizer: auto\n    pivot_behind_mm: 100.0\n'
                      '    focal_px: 0.0\n')
    out = tmp_path / 'out.csv'
    assert main([str(tmp_path), '--csv', str(out), '--focal-px', '300', '--cx', '160',
                 '--cy', '120', '--params', str(params), '--quiet']) == 0
    _check(out, cfg, truth)


def _image_msg(ts, img, t):
    Image = ts.types['sensor_msgs/msg/Image']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    return Image(header=Header(stamp=Time(sec=int(t), nanosec=int((t % 1) * 1e9)), frame_id='cam'),
                 height=img.shape[0], width=img.shape[1], encoding='bgr8', is_bigendian=0,
                 step=img.shape[1] * 3, data=img.reshape(-1))


def _compressed_msg(ts, img, t):
    Msg = ts.types['sensor_msgs/msg/CompressedImage']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    ok, buf = cv2.imencode('.jpg', img, [cv2.IMWRITE_JPEG_QUALITY, 90])
    return Msg(header=Header(stamp=Time(sec=int(t), nanosec=int((t % 1) * 1e9)), frame_id='cam'),
               format='jpeg', data=buf.reshape(-1))


@pytest.mark.parametrize('kind', ['raw', 'compressed'])
def test_bag(tmp_path, renders, kind):
    """A rosbag2 (sqlite3) with an image topic plus another topic: header stamps, β_p vs truth."""
    cfg, frames = renders.rendered('face_loss')
    truth = [fp for fp, _ in frames[:N]]
    ts = get_typestore(Stores.ROS2_JAZZY)
    bag = tmp_path / 'bag'
    msgtype = 'sensor_msgs/msg/Image' if kind == 'raw' else 'sensor_msgs/msg/CompressedImage'
    make = _image_msg if kind == 'raw' else _compressed_msg
    with Writer(bag, version=9) as w:
        conn = w.add_connection('/camera/image_raw', msgtype, typestore=ts)
        other = w.add_connection('/chatter', 'std_msgs/msg/String', typestore=ts)
        for fp, img in frames[:N]:
            t = 100.0 + fp.t
            w.write(conn, int(t * 1e9), ts.serialize_cdr(make(ts, img, t), msgtype))
        w.write(other, int(200e9), ts.serialize_cdr(ts.types['std_msgs/msg/String'](data='x'),
                                                    'std_msgs/msg/String'))
    out = tmp_path / 'out.csv'
    assert main([str(bag), '--csv', str(out), '--quiet']) == 0
    rows = _check(out, cfg, truth)
    assert float(rows[0]['stamp_s']) == pytest.approx(100.0)
    assert main([str(bag), '--csv', str(out), '--topic', '/nope', '--quiet']) == 2


def test_errors_and_help(tmp_path, capsys):
    """Missing input and bad params fail with a message (exit 2); --help documents the columns."""
    assert main([str(tmp_path / 'missing.avi'), '--csv', str(tmp_path / 'o.csv')]) == 2
    assert 'does not exist' in capsys.readouterr().err
    bad = tmp_path / 'p.yaml'
    bad.write_text('localizer: sonar\n')
    assert main([str(tmp_path), '--csv', str(tmp_path / 'o.csv'), '--params', str(bad)]) == 2
    with pytest.raises(SystemExit):
        main(['--help'])
    text = capsys.readouterr().out
    assert ','.join(COLUMNS) in text and 'neutral' in text and '--focal-px' in text
    assert load_params(None).localizer == 'auto'
