"""The multi-face ground-truth set: motion scripts and scenes rendered on the 3D head.

Every script starts the way a user is told to start a recording: looking straight ahead. Some
hold that neutral for seconds, some start moving right after the first frame. The cases combine
each face with cameras (320x240 and 640x480, several focal lengths, principal point off-centre),
distances 550-700 mm, heads off the optical axis, backgrounds, noise, JPEG, lighting, 10 and 30
fps, a board in front of the face and the face leaving the frame. :func:`written_case` renders
one case to a folder of PNG frames plus a ground-truth CSV, the input a user gives
``headchair_estimate``.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import pathlib
from typing import Callable, Dict, Iterator, List, Sequence, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .head3d import HeadShape
from .head_scene import HeadScene, HeadTruth, render_head_with_truth
from .render import RenderConfig
from .sequences import FramePose, Keyframe, driving_script, lighting, sample, static_test


def sweep_from_first_frame(amplitude_deg: float = 20.0, period_s: float = 4.0) -> List[Keyframe]:
    """One neutral frame, then at once a yaw sweep ±amplitude with a little pitch and roll."""
    q = period_s / 4.0
    return [Keyframe(0.0, 0.0, 0.0, ramp_s=0.0),
            Keyframe(amplitude_deg, 4.0, 0.0, ramp_s=q, roll_deg=3.0),
            Keyframe(-amplitude_deg, -4.0, 0.0, ramp_s=2 * q, roll_deg=-3.0),
            Keyframe(0.0, 0.0, 0.3, ramp_s=q)]


def pitch_holds() -> List[Keyframe]:
    """Neutral 1 s, then pitch forward and back (±6°, ±12°) combined with small yaws and rolls."""
    script = [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0)]
    for pitch, yaw, roll in ((6, 0, 0), (-6, 5, 2), (12, -8, -4), (-12, 10, 0), (8, 15, 5)):
        script += [Keyframe(yaw, pitch, 0.8, roll_deg=roll), Keyframe(0.0, 0.0, 0.4)]
    return script


def occlusion_and_exit() -> List[Keyframe]:
    """Neutral, a turn, a board over the face, the head out of the frame and back, a turn.

    Neutral 1.5 s, a turn, a board sliding over the face and away, the head leaving the frame
    sideways and coming back, then a turn the other way: re-acquisition without junk.
    """
    return [Keyframe(0.0, 0.0, 1.5, ramp_s=0.0),
            Keyframe(10.0, 5.0, 0.8),
            Keyframe(10.0, 5.0, 1.2, ramp_s=0.5, board=1.0),
            Keyframe(0.0, 0.0, 0.3, ramp_s=0.5, board=1.0),
            Keyframe(0.0, 0.0, 1.0, ramp_s=0.5, board=0.0),
            Keyframe(0.0, 0.0, 1.0, ramp_s=0.8, shift_mm=(420.0, 0.0)),
            Keyframe(0.0, 0.0, 0.6, ramp_s=0.0, shift_mm=(420.0, 0.0), face_visible=False),
            Keyframe(0.0, 0.0, 1.2, ramp_s=0.8, shift_mm=(0.0, 0.0)),
            Keyframe(-12.0, -6.0, 1.0)]


def mixed_short() -> List[Keyframe]:
    """10 s of everything: the sequence of the accuracy tests.

    Neutral 1 s, ±20° yaw holds, pitch ±8-10° holds, a board over the face and away, the head
    out of the frame and back, a last turn.
    """
    return [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0),
            Keyframe(20.0, 0.0, 0.5, ramp_s=0.6),
            Keyframe(-20.0, 3.0, 0.5, ramp_s=0.9, roll_deg=-4.0),
            Keyframe(0.0, 10.0, 0.6, ramp_s=0.6),
            Keyframe(8.0, -8.0, 0.6, ramp_s=0.6, roll_deg=4.0),
            Keyframe(0.0, 0.0, 0.8, ramp_s=0.4, board=1.0),
            Keyframe(0.0, 0.0, 0.4, ramp_s=0.4),
            Keyframe(0.0, 0.0, 0.5, ramp_s=0.6, shift_mm=(420.0, 0.0)),
            Keyframe(0.0, 0.0, 0.4, ramp_s=0.6),
            Keyframe(12.0, 6.0, 0.5, ramp_s=0.5)]


def geometry_short() -> List[Keyframe]:
    """Neutral 1 s, then yaw holds at ±10 and ±20° and a pitch hold: the geometry cases."""
    return [Keyframe(0.0, 0.0, 1.0, ramp_s=0.0), Keyframe(10.0, 0.0, 0.4),
            Keyframe(20.0, 0.0, 0.4), Keyframe(-10.0, 0.0, 0.4, ramp_s=0.6),
            Keyframe(-20.0, 0.0, 0.4), Keyframe(0.0, 8.0, 0.4, ramp_s=0.6),
            Keyframe(0.0, 0.0, 0.3)]


def slow_slide(mm: float = 60.0) -> List[Keyframe]:
    """Neutral 1.5 s, the calibration turn (±15°), a sideways slide of ``mm`` and back.

    The slide takes 1.5 s each way, with no turn: a user leaning sideways in the chair, which
    the two-eye pivot model reads as a turn.
    """
    return [Keyframe(0.0, 0.0, 1.5, ramp_s=0.0), Keyframe(15.0, 0.0, 0.5),
            Keyframe(-15.0, 0.0, 0.5, ramp_s=0.8), Keyframe(0.0, 0.0, 1.0),
            Keyframe(0.0, 0.0, 1.0, ramp_s=1.5, shift_mm=(mm, 0.0)),
            Keyframe(0.0, 0.0, 1.0, ramp_s=1.5)]


SCRIPTS: Dict[str, Callable[[], List[Keyframe]]] = {
    'mixed_short': mixed_short,
    'geometry_short': geometry_short,
    'static': lambda: static_test(1.0, (5, 10, 15, 20)),
    'sweep_first_frame': sweep_from_first_frame,
    'pitch': pitch_holds,
    'driving': driving_script,
    'occlusion_exit': occlusion_and_exit,
    'slow_slide': slow_slide,
    'lighting': lighting,
}


@dataclasses.dataclass(frozen=True)
class GTCase:
    """One rendered sequence of the set: a scene, a script and a frame rate."""

    name: str
    scene: HeadScene
    script: str
    fps: float = 30.0

    def poses(self) -> List[FramePose]:
        if self.script not in SCRIPTS:
            raise VisionError(f'unknown script {self.script!r}; known: {sorted(SCRIPTS)}')
        return sample(SCRIPTS[self.script](), self.fps)


# Camera/scene variations cycled over the faces (each face meets every camera in the full set).
CAMERAS: Tuple[Tuple[str, Dict[str, object]], ...] = (
    ('320x240 f300 600mm cluttered', dict(width=320, height=240, focal_px=300.0,
                                          face_distance_mm=600.0, face_offset_mm=(35.0, -20.0),
                                          background='cluttered')),
    ('640x480 f560 650mm grey', dict(width=640, height=480, focal_px=560.0,
                                     face_distance_mm=650.0, face_offset_mm=(-60.0, 25.0),
                                     background='plain', principal_px=(330.0, 236.0))),
    ('320x240 f260 700mm skin wall noise+JPEG', dict(width=320, height=240, focal_px=260.0,
                                                     face_distance_mm=700.0,
                                                     face_offset_mm=(-30.0, -35.0),
                                                     background='skin', noise_sigma=4.0,
                                                     jpeg_quality=75)),
    ('640x480 f500 550mm noisy gamma', dict(width=640, height=480, focal_px=500.0,
                                            face_distance_mm=550.0, face_offset_mm=(70.0, 10.0),
                                            background='noisy', gamma=1.25, noise_sigma=3.0)),
)


# Cameras and heads none of the sets above rotates through (bench --other-cameras): a long focal
# length with JPEG and a 60 mm IPD on a 90 mm pivot, a wide angle close up with a 66 mm IPD on a
# 110 mm pivot, a skin-coloured wall at 640x480, a noisy background with a 59 mm IPD on an 85 mm
# pivot. They found failures the sets had not (docs/accuracy.md).
OTHER_CAMERAS: Tuple[Tuple[str, Dict[str, object]], ...] = (
    ('640x480 f700 700mm cluttered JPEG IPD 60 pivot 90',
     dict(width=640, height=480, focal_px=700.0, face_distance_mm=700.0,
          face_offset_mm=(20.0, -40.0), background='cluttered', jpeg_quality=60,
          noise_sigma=2.0, eye_distance_mm=60.0, pivot_behind_mm=90.0)),
    ('320x240 f240 550mm grey gamma 0.8 IPD 66 pivot 110',
     dict(width=320, height=240, focal_px=240.0, face_distance_mm=550.0,
          face_offset_mm=(-45.0, 10.0), background='plain', gamma=0.8, noise_sigma=3.0,
          eye_distance_mm=66.0, pivot_behind_mm=110.0)),
    ('640x480 f520 620mm skin wall JPEG IPD 64',
     dict(width=640, height=480, focal_px=520.0, face_distance_mm=620.0,
          face_offset_mm=(0.0, 30.0), background='skin', jpeg_quality=80, noise_sigma=2.0,
          eye_distance_mm=64.0, pivot_behind_mm=100.0)),
    ('320x240 f330 650mm noisy gamma 1.2 IPD 59 pivot 85',
     dict(width=320, height=240, focal_px=330.0, face_distance_mm=650.0,
          face_offset_mm=(50.0, -10.0), background='noisy', gamma=1.2, noise_sigma=3.0,
          eye_distance_mm=59.0, pivot_behind_mm=85.0)),
)
# mixed_short and sweep_first_frame first (their noise seeds stay); the demo drive and the pitch
# holds since 2026-12-24: nods the eye track did not follow were found there, on no other set.
OTHER_SCRIPTS = ('mixed_short', 'sweep_first_frame', 'driving', 'pitch')


def other_camera_cases(faces: Sequence[str], fps: float = 10.0) -> List[GTCase]:
    """Every face x OTHER_CAMERAS x OTHER_SCRIPTS (noise seed 100 + 7 x face + script)."""
    return [GTCase(f'{name}/{script}@{fps:g}fps [{label}]',
                   HeadScene(RenderConfig(seed=100 + fi * 7 + si, **cam), face=name), script, fps)
            for label, cam in OTHER_CAMERAS for fi, name in enumerate(faces)
            for si, script in enumerate(OTHER_SCRIPTS)]


# A key light beside the camera (HeadScene.light: azimuth, elevation, ambient): a window on the
# user's left, a desk lamp above on the right. No other set lights the head from one side.
KEY_LIGHTS: Tuple[Tuple[float, float, float], ...] = ((60.0, 20.0, 0.3), (-50.0, 35.0, 0.4))
LIT_SCRIPTS = ('mixed_short', 'sweep_first_frame')


def lit_cases(faces: Sequence[str], fps: float = 10.0) -> List[GTCase]:
    """Every face x KEY_LIGHTS x LIT_SCRIPTS, the camera cycling over CAMERAS (seed 500 + ...)."""
    out = []
    for fi, name in enumerate(faces):
        for li, light in enumerate(KEY_LIGHTS):
            for si, script in enumerate(LIT_SCRIPTS):
                label, cam = CAMERAS[(fi + li + 2 * si) % len(CAMERAS)]
                cfg = RenderConfig(seed=500 + fi * 13 + li * 3 + si, **cam)
                light_label = f'light {light[0]:+.0f}/{light[1]:.0f} deg, ambient {light[2]:g}'
                out.append(GTCase(f'{name}/{script}@{fps:g}fps [{label}, {light_label}]',
                                  HeadScene(cfg, face=name, light=light), script, fps))
    return out


# The scripts of bench/accuracy_multiface.py (script, fps), run per face; --quick: QUICK_SCRIPTS.
FULL_SCRIPTS = (('static', 30.0), ('sweep_first_frame', 10.0), ('pitch', 30.0),
                ('driving', 10.0), ('occlusion_exit', 30.0))
QUICK_SCRIPTS = (('static', 30.0), ('sweep_first_frame', 10.0), ('occlusion_exit', 10.0))


def multiface_cases(faces: Sequence[str], scripts: Sequence[Tuple[str, float]],
                    cameras: Sequence[int] = (0, 1, 2, 3)) -> List[GTCase]:
    """Cases for every face x script; the camera rotates with the script and face index."""
    out = []
    for fi, name in enumerate(faces):
        for si, (script, fps) in enumerate(scripts):
            cam_label, cam = CAMERAS[cameras[(fi + si) % len(cameras)]]
            cfg = RenderConfig(seed=fi * 31 + si, **cam)
            out.append(GTCase(f'{name}/{script}@{fps:g}fps [{cam_label}]',
                              HeadScene(cfg, face=name), script, fps))
    return out


def full_set_case(face: str, script: str) -> GTCase:
    """One case of the bench's full set exactly as the bench renders it (camera, noise seed)."""
    return next(c for c in multiface_cases([face], FULL_SCRIPTS)
                if c.name.startswith(f'{face}/{script}@'))


def accuracy_test_set() -> List[GTCase]:
    """The small set the accuracy tests assert on.

    Every face once in ``mixed_short`` at 10 fps (the camera rotating over CAMERAS), two faces
    also in ``sweep_first_frame``.
    """
    from .faces import FACES
    faces = list(FACES)
    return (multiface_cases(faces, [('mixed_short', 10.0)])
            + multiface_cases(faces[:2], [('sweep_first_frame', 10.0)], cameras=(2, 3)))


def geometry_cases(face: str = 'astronaut', script: str = 'static', fps: float = 30.0
                   ) -> List[GTCase]:
    """Pivot 80 / 120 mm and IPD 58 / 68 mm (the estimator assumes 100 and 63)."""
    base = dict(CAMERAS[0][1])
    out = []
    for label, kw in (('pivot 80 mm', dict(pivot_behind_mm=80.0)),
                      ('pivot 120 mm', dict(pivot_behind_mm=120.0)),
                      ('IPD 58 mm', dict(eye_distance_mm=58.0)),
                      ('IPD 68 mm', dict(eye_distance_mm=68.0))):
        cfg = RenderConfig(**{**base, **kw})
        out.append(GTCase(f'{face}/{script}@{fps:g}fps [{label}]', HeadScene(cfg, face=face),
                          script, fps))
    return out


TRUTH_COLUMNS = ('frame', 'stamp_s', 'yaw_deg', 'pitch_deg', 'roll_deg', 'eyes_visible',
                 'right_iris_x', 'right_iris_y', 'left_iris_x', 'left_iris_y', 'settled',
                 'shift_mm')


def render_case(case: GTCase) -> Iterator[Tuple[FramePose, np.ndarray, HeadTruth]]:
    """Yield (pose, BGR frame, truth) for every frame of a case."""
    for fp in case.poses():
        img, truth = render_head_with_truth(case.scene, fp.pose, fp.frame)
        yield fp, img, truth


def written_case(case: GTCase, folder: pathlib.Path) -> Tuple[pathlib.Path, pathlib.Path]:
    """Render a case to ``folder/frames/%05d.png`` and ``folder/truth.csv``; returns both paths.

    Truth columns: frame, stamp_s, yaw/pitch/roll (deg, REP 103), eyes_visible (0-2 irises in
    the frame and not occluded), the true iris centres (px; row order user's right, left),
    settled (inside a hold) and shift_mm (how far the whole head has moved from its neutral place).
    """
    folder = pathlib.Path(folder)
    frames = folder / 'frames'
    frames.mkdir(parents=True, exist_ok=True)
    truth_csv = folder / 'truth.csv'
    with truth_csv.open('w', newline='') as f:
        out = csv.writer(f)
        out.writerow(TRUTH_COLUMNS)
        for fp, img, truth in render_case(case):
            if not cv2.imwrite(str(frames / f'{fp.frame:05d}.png'), img):
                raise VisionError(f'cannot write frames to {frames}')
            p = fp.pose
            out.writerow([fp.frame, f'{fp.t:.6f}', f'{p.yaw_deg:.4f}', f'{p.pitch_deg:.4f}',
                          f'{p.roll_deg:.4f}', truth.eyes_visible,
                          *(f'{v:.3f}' for v in truth.iris_px.ravel()), int(fp.settled),
                          f'{math.hypot(*p.shift_mm):.1f}'])
    return frames, truth_csv


__all__ = ['CAMERAS', 'GTCase', 'HeadShape', 'SCRIPTS', 'TRUTH_COLUMNS', 'accuracy_test_set',
           'geometry_cases', 'geometry_short', 'mixed_short', 'multiface_cases',
           'occlusion_and_exit', 'pitch_holds', 'render_case', 'slow_slide',
           'sweep_from_first_frame', 'written_case']
