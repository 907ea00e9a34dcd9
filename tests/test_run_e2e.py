"""`./run.sh` end to end on the rendered drive: recorded, driven as scripted, stopped, reported.

The drive (headchair_vision's driving_script, times from the first frame): neutral 0-2 s
(auto-calibration), pitch forward 2.4 s on, yaw left 4.8-6.8 s, straight, yaw right
9.1-11.1 s, straight, face out of frame 12.5-13.1 s, then neutral and pitch back: stop.
Windows below start ~0.6 s after each change to leave room for the ramps and the chair's lag.
"""
from __future__ import annotations

import numpy as np
import pytest

from headchair_sim.experiments.figures import FIGURES
from headchair_sim.experiments.series import load_experiment

SCRIPT_FRAMES = 549            # driving_script at 30 fps (18.3 s)
EVERY_FRAME = ('/headchair/features', '/headchair/pose/homography', '/headchair/pose/flow',
               '/headchair/head')
CONTRACT = ('/camera/image_raw', '/camera/camera_info', '/headchair/cmd_vel_ref', '/cmd_vel',
            '/headchair/cmd_vel_stamped', '/odom', '/headchair/chair_state',
            '/headchair/control_status', '/diagnostics') + EVERY_FRAME


def _mean_in(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    sel = (t >= a) & (t <= b)
    assert sel.sum() >= 5, f'no samples in {a}-{b} s'
    return float(np.mean(y[sel]))


@pytest.fixture(scope='module')
def exp(demo_run):
    return load_experiment(demo_run.bag)


def test_bag_holds_every_topic_with_consistent_counts(demo_run, exp) -> None:
    """Every frame of the input is recorded; each vision/fusion stage has one message per frame."""
    assert 'bag:' in demo_run.output and 'report:' in demo_run.output
    missing = [t for t in CONTRACT if exp.counts.get(t, 0) == 0]
    assert not missing, f'topics missing from the bag: {missing}'
    frames = exp.counts['/camera/image_raw']
    # camera_node publishes the newest frame, so a busy machine may skip a few; it never repeats.
    assert SCRIPT_FRAMES * 0.95 <= frames <= SCRIPT_FRAMES, 'the run must end with the input'
    assert exp.counts['/camera/camera_info'] == frames
    for topic in EVERY_FRAME:
        assert frames * 0.97 <= exp.counts[topic] <= frames, topic
    odom_rate = exp.counts['/odom'] / exp.duration
    assert 40 <= odom_rate <= 55, f'/odom at {odom_rate:.1f} Hz, expected ~50'


def test_chair_drives_the_script_and_stops_for_face_loss(exp) -> None:
    """Forward, then left (ω > 0), straight, right (ω < 0); zero command during the face loss."""
    t_frame0 = exp.get('/camera/image_raw')['stamp'][0]
    odom = exp.get('/odom')
    t = odom['stamp'] - t_frame0
    u, w = odom['u'], odom['w']
    assert _mean_in(t, u, 0.0, 1.8) == pytest.approx(0.0, abs=1e-3), 'moved before calibration'
    assert _mean_in(t, u, 3.2, 4.4) > 0.05, 'did not go forward'
    left = _mean_in(t, w, 5.4, 6.8)
    right = _mean_in(t, w, 9.7, 11.1)
    assert left > 0.1 and right < -0.1, f'turns wrong: left {left:.2f}, right {right:.2f} rad/s'
    assert abs(_mean_in(t, w, 7.6, 8.7)) < 0.3 * left, 'did not go straight between the turns'
    cmd = exp.get('/cmd_vel')
    tc = cmd.recv - t_frame0
    face_lost = (tc >= 12.5) & (tc <= 13.1)
    assert np.any(face_lost & (np.abs(cmd['u']) < 1e-6) & (np.abs(cmd['w']) < 1e-6)), \
        'the command did not reach zero during the face-loss segment'
    assert np.max(np.abs(cmd['u'][tc > 13.1])) < 1e-6, 'moved again after the face loss'
    assert _mean_in(t, np.abs(u), 14.0, 18.0) < 0.005, 'the chair did not stop'
    status = exp.get('/headchair/control_status')
    assert np.any(np.isin(status['state'], (4, 5)) & (status.recv - t_frame0 > 12.5)), \
        'the face loss was not a safety stop'


def test_every_report_figure_exists(demo_run, exp) -> None:
    """All five figures and summary.md, non-empty, with the frame count and a stop in it."""
    for name in FIGURES:
        assert (demo_run.report / name).stat().st_size > 10_000, name
    summary = (demo_run.report / 'summary.md').read_text()
    assert f"- frames: {exp.counts['/camera/image_raw']} " in summary
    assert 'safety stop(s).' in summary and '0 safety stop(s).' not in summary
