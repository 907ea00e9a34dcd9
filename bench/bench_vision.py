#!/usr/bin/env python3
"""Speed of the vision pipeline (paper §2.1-2.1.1) per stage, single thread, on rendered frames.

Run by hand:  .venv/bin/python bench/bench_vision.py [--frames N]
Prints median and p95 (ms) per stage and total at 320x240 and 640x480. Target:
total <= 2 ms at 320x240 and <= 6 ms at 640x480 on the project machine (the paper ran 10 fps).
Frames are rendered first (not timed); the first 30 frames (acquisition, calibration) are
excluded so the numbers describe steady tracking; acquisition frames are reported separately.
"""
from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import RenderConfig
from headchair_vision.core.sequences import render_sequence, sequence

STAGES = ('equalize', 'localize', 'corners', 'kmeans', 'correlation', 'track_estimate', 'total')


def bench(width: int, height: int, focal: float, frames: int, background: str) -> None:
    cfg = RenderConfig(width=width, height=height, focal_px=focal, background=background,
                       noise_sigma=3.0)
    data = list(render_sequence(cfg, sequence('static')[:frames]))
    proc = FrameProcessor()
    times = {s: [] for s in STAGES}
    wall, acquisition = [], []
    for i, (fp, img) in enumerate(data):
        t0 = time.perf_counter()
        res = proc.process(img, fp.t, cfg.camera_matrix)
        dt = time.perf_counter() - t0
        if i < 30:
            acquisition.append(dt)
            continue
        wall.append(dt)
        for s in STAGES:
            times[s].append(res.timings.get(s, 0.0))
    print(f'\n{width}x{height} ({background} background, {len(wall)} tracked frames)')
    print(f'{"stage":<16}{"median ms":>10}{"p95 ms":>10}')
    for s in STAGES:
        v = np.array(times[s]) * 1e3
        print(f'{s:<16}{np.median(v):>10.3f}{np.percentile(v, 95):>10.3f}')
    w = np.array(wall) * 1e3
    print(f'{"wall (process)":<16}{np.median(w):>10.3f}{np.percentile(w, 95):>10.3f}')
    a = np.array(acquisition) * 1e3
    print(f'{"acquisition":<16}{np.median(a):>10.3f}{np.percentile(a, 95):>10.3f}'
          '   (first 30 frames)')


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--frames', type=int, default=400)
    p.add_argument('--background', default='cluttered')
    a = p.parse_args()
    cv2.setNumThreads(1)
    print(f'OpenCV {cv2.__version__}, threads {cv2.getNumThreads()}')
    bench(320, 240, 300.0, a.frames, a.background)
    bench(640, 480, 600.0, a.frames, a.background)


if __name__ == '__main__':
    main()
