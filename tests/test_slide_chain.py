"""A user leaning sideways, camera to chair: `./run.sh` on a rendered 3D head that slides.

The two-eye model reads a sideways slide of the whole head as a turn (a slow 60 mm slide was a
valid 26.7° β_p, headchair_vision/test/test_slide.py), which would turn the chair at full rate.
Here the whole graph runs on a 30 fps and a 10 fps video of the astronaut on the curved 3D head
(a video plays at its own rate), and at 10 fps in front of a skin-coloured wall, where the face
is found by Haar and has no skin outline (the body below the face is the witness there): neutral
(auto-calibration and enable), a turn to the left (the chair must turn: the chain drives, and
the slide check learns that this face's outline stays put while the eyes swing), neutral, then
a slow 60 mm slide with no turn and back. Measured at the chair end (/odom of the emulated
chair): no turn while the head is slid.
"""
from __future__ import annotations

import pathlib
import sys

import cv2
import numpy as np
import pytest

from headchair_sim.experiments.series import load_experiment
from headchair_vision.core.gt_cases import CAMERAS
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.sequences import Keyframe, sample

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from conftest import missing_executables  # noqa: E402

SLIDE_MM = 60.0
SCRIPT = [Keyframe(0.0, 0.0, 3.0, ramp_s=0.0), Keyframe(15.0, 0.0, 1.5, ramp_s=0.6),
          Keyframe(0.0, 0.0, 1.5, ramp_s=0.6),
          Keyframe(0.0, 0.0, 1.5, ramp_s=1.5, shift_mm=(SLIDE_MM, 0.0)),
          Keyframe(0.0, 0.0, 1.5, ramp_s=1.5)]
LAG = 0.6                      # s: ramp, pipeline and chair response before a window opens
TURN = (3.0 + 0.6 + LAG, 3.0 + 0.6 + 1.5)   # s of the script: the chair turning for the head
TURN_STARTS = 3.0 - 0.2        # s: a gate fade from here on leaves the gate waiting through it
ATTEMPTS = 3                   # runs, when the gate faded for late poses in the turn


def _write_video(path: pathlib.Path, fps: float, camera: int) -> np.ndarray:
    """Render the script to an MJPG video at ``fps``; returns each frame's sideways shift (mm)."""
    scene = HeadScene(RenderConfig(**CAMERAS[camera][1]), face='astronaut')
    poses = sample(SCRIPT, fps)
    writer = None
    try:
        for fp in poses:
            img, _ = render_head_with_truth(scene, fp.pose, fp.frame)
            if writer is None:
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*'MJPG'), fps,
                                         (img.shape[1], img.shape[0]))
            writer.write(img)
    finally:
        if writer is not None:
            writer.release()
    return np.array([np.hypot(*fp.pose.shift_mm) for fp in poses])


@pytest.fixture(scope='module', params=[(30.0, 0), (10.0, 0), (10.0, 2)],
                ids=['30fps', '10fps', '10fps skin wall'])
def run(request, tmp_path_factory, run_sh):
    missing = missing_executables()
    if missing:
        pytest.fail(f'graph executables not installed: {", ".join(missing)}')
    fps, camera = request.param
    work = tmp_path_factory.mktemp('slide_chain')
    video = work / 'slide.avi'
    shift = _write_video(video, fps, camera)
    params = work / 'camera.yaml'    # the video's own focal length, as a user would give it
    params.write_text('/**/camera_node:\n  ros__parameters:\n'
                      f"    focal_px: {float(CAMERAS[camera][1]['focal_px'])}\n")
    for attempt in range(1, ATTEMPTS + 1):
        done = run_sh(work / f'run{attempt}', '--input', str(video), '--params', str(params))
        done.require_ok()
        exp = load_experiment(done.bag)
        late = _late_in_turn(exp, len(shift), fps)
        if not late or attempt == ATTEMPTS:
            return exp, shift, fps, (done.out / 'logs' / 'vision_node.log').read_text()
        print(f'\nrun {attempt} starved ({late} late-pose fades in the turn): running it again',
              flush=True)


def _late_in_turn(exp, n: int, fps: float) -> int:
    """Gate fades for a late pose while the head turns: a starved machine, not the chain.

    On a loaded 2-core machine the poses of a 10 fps input reach the gate after its 0.14 s fade
    point (measured: the chair then barely turned); such a run says nothing about the slide.
    A fade as the head starts to turn counts too: it ends in the gate waiting for a neutral head
    that does not come back until after the turn (a CI run of 2026-12-25: every pose of the turn
    valid, β 7.5-15.6°, the fade at the ramp and the chair still). The gate names a deadline that
    passed with no pose in time 'no valid head pose' once its fade is over, and a status sampled
    after the fade shows only that.
    """
    status = exp.get('/headchair/control_status')
    t = _script_time(exp.get('/camera/image_raw')['stamp'], status.recv, n, fps)
    late = np.array(['late' in text or 'no valid head pose' in text for text in status.text])
    return int(np.sum(late & (t >= TURN_STARTS) & (t <= TURN[1])))


def _turn_report(exp, n: int, fps: float, vision_log: str) -> str:
    """Why a turn did not turn the chair: each stage's valid poses in it, the gate, the warnings."""
    frames = exp.get('/camera/image_raw')['stamp']
    parts = []
    for topic in ('/headchair/pose/homography', '/headchair/pose/flow', '/headchair/head'):
        pose = exp.get(topic)
        t = _script_time(frames, pose['stamp'], n, fps)
        inside = (t >= TURN[0] - 1.0) & (t <= TURN[1])
        ok = pose['beta_valid'][inside].astype(bool)
        beta = np.degrees(pose['beta'][inside][ok])
        parts.append(f'{topic}: {ok.sum()} of {inside.sum()} valid'
                     + (f', β {beta.min():.1f}..{beta.max():.1f}°' if ok.any() else ''))
    status = exp.get('/headchair/control_status')
    t = _script_time(frames, status.recv, n, fps)
    gate = sorted({text for text, ti in zip(status.text, t) if TURN[0] - 1.0 <= ti <= TURN[1]})
    warnings = [line for line in vision_log.splitlines() if '[WARN]' in line or '[ERROR]' in line]
    return '; '.join(parts) + f'; gate: {gate}; vision warnings: {warnings[-5:]}'


def _script_time(frames: np.ndarray, stamps: np.ndarray, n: int, fps: float) -> np.ndarray:
    """Script seconds of ``stamps``: the last recorded frame is the video's last."""
    index = np.arange(n - len(frames), n) / fps
    return np.interp(stamps, frames, index, left=-1.0, right=index[-1] + 1.0)


def test_the_chair_turns_for_a_turn_and_not_for_a_slide(run):
    exp, shift, fps, vision_log = run
    assert 'head_slide check armed' in vision_log, 'the turn did not arm the slide check'
    frames = exp.get('/camera/image_raw')['stamp']
    odom = exp.get('/odom')
    t = _script_time(frames, odom['stamp'], len(shift), fps)
    w = odom['w']
    turn = (t >= TURN[0]) & (t <= TURN[1])
    assert turn.sum() >= 10 and np.mean(w[turn]) > 0.1, \
        f'the chair did not turn left for the head turn: ω {np.mean(w[turn]):.2f} rad/s; ' \
        + _turn_report(exp, len(shift), fps, vision_log)
    times = np.arange(len(shift)) / fps
    slid = times[shift > 20.0]
    during = (t >= slid[0] + LAG) & (t <= slid[-1])
    assert during.sum() >= 20
    assert np.max(np.abs(w[during])) < 0.05, \
        f'the chair turned while the head slid sideways: |ω| up to {np.max(np.abs(w[during])):.2f}'
