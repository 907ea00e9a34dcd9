"""Render a scripted ground-truth sequence to a video plus CSV.

Usage: python -m headchair_vision.render_cli driving out.avi out.csv [--background plain] ...
The CSV has one row per frame: frame, stamp_s, yaw_deg (β), pitch_deg (α), gain, face_visible,
eyes_closed, settled (inside a hold), and the true pupil pixels of both eyes.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
from typing import List, Optional

from .core.errors import VisionError
from .core.render import BACKGROUNDS, RenderConfig
from .core.sequences import SEQUENCES, sequence, write_sequence


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='python -m headchair_vision.render_cli',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('sequence', choices=sorted(SEQUENCES), help='scripted head motion')
    p.add_argument('video', type=pathlib.Path, help='output video (.avi: MJPG, else mp4v)')
    p.add_argument('csv', type=pathlib.Path, help='output ground-truth CSV')
    p.add_argument('--width', type=int, default=320)
    p.add_argument('--height', type=int, default=240)
    p.add_argument('--focal-px', type=float, default=300.0)
    p.add_argument('--fps', type=float, default=30.0)
    p.add_argument('--background', choices=BACKGROUNDS, default='cluttered')
    p.add_argument('--noise', type=float, default=0.0, help='Gaussian noise sigma (grey levels)')
    p.add_argument('--gamma', type=float, default=1.0)
    p.add_argument('--jpeg', type=int, default=0, help='JPEG round-trip quality (0: none)')
    p.add_argument('--seed', type=int, default=0)
    a = p.parse_args(argv)
    try:
        cfg = RenderConfig(width=a.width, height=a.height, focal_px=a.focal_px,
                           background=a.background, noise_sigma=a.noise, gamma=a.gamma,
                           jpeg_quality=a.jpeg, seed=a.seed)
        write_sequence(cfg, sequence(a.sequence, a.fps), a.video, a.csv, a.fps)
    except VisionError as exc:
        print(f'render: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
