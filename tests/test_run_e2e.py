"""`./run.sh` end to end on the rendered drive: recorded, driven as scripted, stopped, reported.

The segment times come from the script itself (headchair_vision's driving_script: neutral for
auto-calibration, pitch forward, yaw left, straight, yaw right, straight, face out of frame,
neutral, pitch back), so the checks follow the script if it changes. Each window starts
0.6 s after its segment's hold begins, room for the ramps and the chair's lag.
"""
from __future__ import annotations

import pathlib
import sys

import numpy as np
import pytest

from headchair_sim.experiments.autoenable_timing import auto_enable_steps, first_both_eyes
from headchair_sim.experiments.figures import FIGURES
from headchair_sim.experiments.series import load_experiment

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from drive_script import SCRIPT_FRAMES, holds, script_time, segment  # noqa: E402

LAG = 0.6                      # s: ramp, pipeline and chair response before a window opens
EVERY_FRAME = ('/headchair/features', '/headchair/pose/homography', '/headchair/pose/flow',
               '/headchair/head')
CONTRACT = ('/camera/image_raw', '/camera/camera_info', '/headchair/cmd_vel_ref', '/cmd_vel',
            '/headchair/cmd_vel_stamped', '/odom', '/headchair/chair_state',
            '/headchair/control_status', '/diagnostics') + EVERY_FRAME


def _mean_in(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    sel = (t >= a) & (t <= b)
    assert sel.sum() >= 5, f'no samples in {a}-{b} s'
    return float(np.mean(y[sel]))


def _gate_story(exp) -> str:
    """The gate's state changes with script times, for a failure message."""
    frames = exp.get('/camera/image_raw')['stamp']
    status = exp.get('/headchair/control_status')
    out, last = [], None
    for t, state, reason in zip(script_time(frames, status.recv), status['state'], status.text):
        if (state, reason) != last:
            out.append(f'{t:.2f} s {int(state)} ({reason})')
            last = (state, reason)
    return '; '.join(out)


@pytest.fixture(scope='module')
def exp(demo_run):
    return load_experiment(demo_run.bag)


def test_bag_holds_every_topic_with_consistent_counts(demo_run, exp) -> None:
    """Recorded to the input's end; each vision/fusion stage: one message per processed frame."""
    assert 'bag:' in demo_run.output and 'report:' in demo_run.output
    missing = [t for t in CONTRACT if exp.counts.get(t, 0) == 0]
    assert not missing, f'topics missing from the bag: {missing}'
    frames = exp.counts['/camera/image_raw']
    # camera_node publishes the newest frame, so a busy machine may skip a few; it never repeats.
    assert SCRIPT_FRAMES * 0.95 <= frames <= SCRIPT_FRAMES, 'the run must end with the input'
    assert exp.counts['/camera/camera_info'] == frames
    # vision_node may take images best-effort, depth 1 (QoS contract), so on a loaded machine it
    # skips some; but every frame it processes yields exactly one message of each vision stage,
    # and fusion one fused pose per processed frame.
    feats = exp.counts['/headchair/features']
    assert 0.85 * frames <= feats <= frames, f'vision processed {feats} of {frames} frames'
    for topic in ('/headchair/pose/homography', '/headchair/pose/flow'):
        assert abs(exp.counts[topic] - feats) <= 1, topic
    assert abs(exp.counts['/headchair/head'] - feats) <= 0.03 * feats
    odom_rate = exp.counts['/odom'] / exp.duration
    assert 40 <= odom_rate <= 55, f'/odom at {odom_rate:.1f} Hz, expected ~50'


def test_chair_drives_the_script_and_stops_for_face_loss(exp) -> None:
    """Forward, then left (ω > 0), straight, right (ω < 0); zero command during the face loss."""
    # Script time of a stamp, read off the recorded frames: the last is the script's last and a
    # file's frames are never dropped after the first, but a loaded machine publishes them late
    # (the video then runs slower than 30 fps: a fixed 30 fps clock put the forward drive
    # inside the neutral).
    frames = exp.get('/camera/image_raw')['stamp']
    odom = exp.get('/odom')
    t = script_time(frames, odom['stamp'])
    u, w = odom['u'], odom['w']
    neutral = segment(lambda k: True)
    forward = segment(lambda k: k.pitch_deg > 5 and k.yaw_deg == 0)
    left = segment(lambda k: k.yaw_deg > 5)
    right = segment(lambda k: k.yaw_deg < -5)
    straight = next((a, b) for a, b, k in holds() if left[1] <= a < right[0]
                    and k.yaw_deg == 0)
    lost = segment(lambda k: not k.face_visible)
    first = script_time(frames, exp.get('/headchair/features')['stamp'][:1])[0]
    # auto-enable needs ~1-1.5 s of the neutral (docs/calibration.md): skip no more
    assert first < neutral[1] - 2.5, (f"vision's first frame is at {first:.2f} s of the script: "
                                      'the neutral needed for auto-calibration was skipped')
    assert np.max(np.abs(u[t < neutral[1]])) < 1e-3, 'moved before calibration'
    assert _mean_in(t, u, forward[0] + LAG, forward[1]) > 0.05, \
        f'did not go forward; gate: {_gate_story(exp)}'
    w_left = _mean_in(t, w, left[0] + LAG, left[1])
    w_right = _mean_in(t, w, right[0] + LAG, right[1])
    assert w_left > 0.1 and w_right < -0.1, f'turns: left {w_left:.2f}, right {w_right:.2f} rad/s'
    assert abs(_mean_in(t, w, straight[0] + LAG, straight[1])) < 0.3 * w_left, \
        'did not go straight between the turns'
    cmd = exp.get('/cmd_vel')
    tc = script_time(frames, cmd.recv)
    in_loss = (tc >= lost[0]) & (tc <= lost[1] + 0.1)
    assert np.any(in_loss & (np.abs(cmd['u']) < 1e-3) & (np.abs(cmd['w']) < 1e-3)), \
        'the command did not reach zero during the face-loss segment'
    assert np.max(np.abs(cmd['u'][tc > lost[1] + 0.1])) < 0.01, 'moved again after the face loss'
    assert _mean_in(t, np.abs(u), lost[1] + 1.0, t[-1]) < 0.005, 'the chair did not stop'
    status = exp.get('/headchair/control_status')
    stopped = np.isin(status['state'], (4, 5)) & (script_time(frames, status.recv) > lost[0])
    assert np.any(stopped), 'the face loss was not a safety stop'


def test_auto_enable_drives_before_the_neutral_hold_ends(exp) -> None:
    """Vision neutral, control neutral and enable all land inside the script's neutral hold.

    Then the forward pitch that follows is driven from its start. How fast (the demo's 1.5 s
    target from the first frame with both eyes) is a speed figure: bench/auto_enable_delay.py.
    """
    steps = auto_enable_steps(exp)
    assert steps is not None, 'vision never measured both eyes'
    frames = exp.get('/camera/image_raw')['stamp']
    t_eyes = first_both_eyes(exp)
    neutral = segment(lambda k: True)                 # the first hold: neutral, 4 s
    at_eyes, at_active = script_time(frames, [t_eyes, t_eyes + steps['gate ACTIVE']])
    story = ', '.join(f'{k} {v:.2f} s' for k, v in steps.items())
    assert np.isfinite(at_active), f'the gate never became active ({story}); {_gate_story(exp)}'
    assert at_active < neutral[1], (
        f'ACTIVE at script {at_active:.2f} s, after the neutral hold ({neutral[1]:.1f} s); first '
        f'eyes at {at_eyes:.2f} s, then {story}; gate: {_gate_story(exp)}')


def test_every_report_figure_exists(demo_run, exp) -> None:
    """All five figures and summary.md, non-empty, with the frame count and a stop in it."""
    for name in FIGURES:
        assert (demo_run.report / name).stat().st_size > 10_000, name
    summary = (demo_run.report / 'summary.md').read_text()
    assert f"- frames: {exp.counts['/camera/image_raw']} " in summary
    assert 'safety stop(s).' in summary and '0 safety stop(s).' not in summary
