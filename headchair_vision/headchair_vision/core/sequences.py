"""Scripted head-motion sequences for the renderer: static test, sweeps, driving, face loss.

A script is a list of :class:`Keyframe` segments (hold or smooth cosine ramp); sampling it at the
frame rate gives one :class:`FramePose` per frame. The same scripts feed the tests, the benchmark,
camera_node's built-in rendered source and the demo, so they are plain data, cheap to generate.
"""
from __future__ import annotations

import csv
import dataclasses
import pathlib
from typing import Callable, Dict, Iterator, List, Sequence, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .render import Pose, RenderConfig, eyes_in_frame, render_frame, true_eye_pixels


@dataclasses.dataclass(frozen=True)
class Keyframe:
    """Reach (yaw, pitch, gain) over ``ramp_s`` with a cosine ease, then hold ``hold_s``."""

    yaw_deg: float
    pitch_deg: float
    hold_s: float
    ramp_s: float = 0.4
    gain: float = 1.0
    face_visible: bool = True
    eyes_closed: bool = False
    roll_deg: float = 0.0
    board: float = 0.0                          # board in front of the face: 0 none, 1 covering
    shift_mm: Tuple[float, float] = (0.0, 0.0)  # sideways/vertical head translation


@dataclasses.dataclass(frozen=True)
class FramePose:
    """Ground truth of one frame: time (s), pose, and whether the frame is settled in a hold."""

    frame: int
    t: float
    pose: Pose
    settled: bool


def sample(script: Sequence[Keyframe], fps: float = 30.0, settle_s: float = 0.3) -> List[FramePose]:
    """Sample a keyframe script at ``fps``; ``settled`` marks holds ``settle_s`` after a ramp."""
    if fps <= 0:
        raise VisionError('fps must be > 0')
    out: List[FramePose] = []
    yaw, pitch, gain, roll, board, shift = 0.0, 0.0, 1.0, 0.0, 0.0, np.zeros(2)
    t0 = 0.0
    dt = 1.0 / fps
    for key in script:
        t_end = t0 + key.ramp_s + key.hold_s
        while len(out) * dt < t_end - 1e-9:
            t = len(out) * dt
            u = min(1.0, (t - t0) / key.ramp_s) if key.ramp_s > 0 else 1.0
            w = 0.5 - 0.5 * np.cos(np.pi * u)
            pose = Pose(yaw_deg=yaw + w * (key.yaw_deg - yaw),
                        pitch_deg=pitch + w * (key.pitch_deg - pitch),
                        gain=gain + w * (key.gain - gain),
                        face_visible=key.face_visible, eyes_closed=key.eyes_closed,
                        roll_deg=roll + w * (key.roll_deg - roll),
                        board=board + w * (key.board - board),
                        shift_mm=tuple(float(v) for v in
                                       shift + w * (np.array(key.shift_mm) - shift)))
            settled = t - t0 >= key.ramp_s + settle_s
            out.append(FramePose(len(out), t, pose, settled))
        yaw, pitch, gain, t0 = key.yaw_deg, key.pitch_deg, key.gain, t_end
        roll, board, shift = key.roll_deg, key.board, np.array(key.shift_mm, float)
    return out


def static_test(hold_s: float = 1.5, levels: Sequence[float] = (5, 10, 15, 20)) -> List[Keyframe]:
    """Paper's static test (Figs. 11-12): from 0 to each of ±5, ±10, ±15, ±20° and back, held."""
    script = [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0)]
    for level in levels:
        for sign in (1.0, -1.0):
            script += [Keyframe(sign * level, 0.0, hold_s), Keyframe(0.0, 0.0, 0.6)]
    return script


def sweep(amplitude_deg: float = 20.0, period_s: float = 4.0, cycles: int = 1,
          axis: str = 'yaw') -> List[Keyframe]:
    """Smooth back-and-forth sweep of yaw or pitch between ±amplitude (no holds)."""
    if axis not in ('yaw', 'pitch'):
        raise VisionError("axis must be 'yaw' or 'pitch'")
    quarter = period_s / 4.0
    script = [Keyframe(0.0, 0.0, 0.5, ramp_s=0.0)]
    for _ in range(cycles):
        for a, ramp in ((amplitude_deg, quarter), (-amplitude_deg, 2 * quarter), (0.0, quarter)):
            yaw, pitch = (a, 0.0) if axis == 'yaw' else (0.0, a)
            script.append(Keyframe(yaw, pitch, 0.0, ramp_s=ramp))
    return script


def driving_script() -> List[Keyframe]:
    """Demo drive: still neutral 4 s (calibration), forward, left, straight, right, stop.

    Pitch forward (α > 0) means go, yaw holds turn, pitch back means stop; the light drops to
    gain 0.7 halfway and the face leaves the frame for 0.6 s near the end.
    """
    return [
        # neutral: auto-enable needs ~2 s of it (vision's own calibration, a still window,
        # vision and control calibration); 4 s leaves room for a loaded machine
        Keyframe(0.0, 0.0, 4.0, ramp_s=0.0),
        Keyframe(0.0, 15.0, 2.0),                      # pitch forward: go
        Keyframe(15.0, 15.0, 2.0),                     # turn left
        Keyframe(0.0, 15.0, 1.5, gain=0.7),            # straight, lighting drops
        Keyframe(-15.0, 15.0, 2.0, gain=0.7),          # turn right
        Keyframe(0.0, 15.0, 1.0, gain=0.7),
        Keyframe(0.0, 15.0, 0.6, ramp_s=0.0, gain=0.7, face_visible=False),   # face lost
        Keyframe(0.0, 0.0, 1.0, gain=0.7),             # face back at neutral
        Keyframe(0.0, -12.0, 1.5, gain=0.7),           # pitch back: stop
        Keyframe(0.0, 0.0, 1.5, gain=0.7),
    ]


def face_loss(hold_s: float = 1.0) -> List[Keyframe]:
    """Face present, out of frame, back, turned: checks that nothing is estimated without a face."""
    return [Keyframe(0.0, 0.0, hold_s, ramp_s=0.0),
            Keyframe(0.0, 0.0, hold_s, ramp_s=0.0, face_visible=False),
            Keyframe(10.0, 0.0, hold_s),
            Keyframe(10.0, 0.0, hold_s, ramp_s=0.0, face_visible=False),
            Keyframe(0.0, 0.0, hold_s)]


def lighting(gains: Sequence[float] = (1.0, 0.6, 1.4, 1.0),
             yaw_deg: float = 10.0) -> List[Keyframe]:
    """Gain steps 0.6-1.4 with alternating yaw holds (illumination robustness)."""
    script = [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0)]
    for i, g in enumerate(gains):
        script += [Keyframe(yaw_deg * (-1) ** i, 0.0, 1.0, gain=g), Keyframe(0.0, 0.0, 0.6, gain=g)]
    return script


def closed_eyes(yaw_deg: float = 10.0) -> List[Keyframe]:
    """Open-eye neutral (calibration), then eyes shut while the head turns both ways."""
    return [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0),
            Keyframe(0.0, 0.0, 0.5, ramp_s=0.0, eyes_closed=True),
            Keyframe(yaw_deg, 0.0, 1.0, eyes_closed=True),
            Keyframe(-yaw_deg, 0.0, 1.0, eyes_closed=True),
            Keyframe(0.0, 0.0, 0.5, eyes_closed=True)]


SEQUENCES: Dict[str, Callable[[], List[Keyframe]]] = {
    'static': static_test, 'static_quick': lambda: static_test(0.6, (10, 20)), 'sweep': sweep,
    'driving': driving_script, 'face_loss': face_loss,
    'lighting': lighting, 'closed_eyes': closed_eyes,
}


def sequence(name: str, fps: float = 30.0) -> List[FramePose]:
    """A named scripted sequence sampled at ``fps``."""
    if name not in SEQUENCES:
        raise VisionError(f'unknown sequence {name!r}; known: {sorted(SEQUENCES)}')
    return sample(SEQUENCES[name](), fps)


def render_sequence(cfg: RenderConfig,
                    poses: Sequence[FramePose]) -> Iterator[Tuple[FramePose, np.ndarray]]:
    """Yield (ground truth, BGR frame) for every pose."""
    for fp in poses:
        yield fp, render_frame(cfg, fp.pose, fp.frame)


GT_COLUMNS = ('frame', 'stamp_s', 'yaw_deg', 'pitch_deg', 'gain', 'face_visible', 'eyes_closed',
              'settled', 'right_eye_x', 'right_eye_y', 'left_eye_x', 'left_eye_y')


def ground_truth_row(cfg: RenderConfig, fp: FramePose) -> Tuple[object, ...]:
    """One ground-truth CSV row; eye pixels are NaN when the eyes are not in the frame."""
    eyes = true_eye_pixels(cfg, fp.pose) if eyes_in_frame(cfg, fp.pose) else np.full((2, 2), np.nan)
    p = fp.pose
    return (fp.frame, f'{fp.t:.6f}', f'{p.yaw_deg:.4f}', f'{p.pitch_deg:.4f}', f'{p.gain:.3f}',
            int(p.face_visible), int(p.eyes_closed), int(fp.settled),
            *(f'{v:.3f}' for v in eyes.ravel()))


def write_sequence(cfg: RenderConfig, poses: Sequence[FramePose], video: pathlib.Path,
                   csv_path: pathlib.Path, fps: float = 30.0) -> None:
    """Write the rendered frames as a video (MJPG .avi, mp4v otherwise) and the ground-truth CSV."""
    video, csv_path = pathlib.Path(video), pathlib.Path(csv_path)
    fourcc = cv2.VideoWriter_fourcc(*('MJPG' if video.suffix.lower() == '.avi' else 'mp4v'))
    writer = cv2.VideoWriter(str(video), fourcc, fps, (cfg.width, cfg.height))
    if not writer.isOpened():
        raise VisionError(f'cannot open video writer for {video}')
    try:
        with csv_path.open('w', newline='') as f:
            out = csv.writer(f)
            out.writerow(GT_COLUMNS)
            for fp, img in render_sequence(cfg, poses):
                writer.write(img)
                out.writerow(ground_truth_row(cfg, fp))
    finally:
        writer.release()
