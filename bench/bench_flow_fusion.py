#!/usr/bin/env python3
"""Speed of vision part 2 per frame: optical flow + pose (FlowProcessor) + fusion (HeadFusion).

Run by hand: ``.venv/bin/python bench/bench_flow_fusion.py``. Part 1 (FrameProcessor) runs first
on every rendered frame and is not timed here (bench/bench_vision.py does); then part 2 is timed
alone,
single thread, per frame: LK forward-backward tracking, the motion-field solve, drift anchoring,
and both Kalman fusions (beta, alpha) including the stamp pairing. Prints median and p95 (ms).
"""
from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np

from headchair_fusion.core import FLOW, HOMOGRAPHY, HeadFusion
from headchair_vision.core import FrameProcessor, RenderConfig
from headchair_vision.core.flow_stage import flow_sample, homography_sample
from headchair_vision.core.flow_processor import FlowProcessor
from headchair_vision.core.sequences import render_sequence, sample, sweep


def bench(width: int, height: int, focal: float, repeats: int) -> dict[str, list[float]]:
    cfg = RenderConfig(width=width, height=height, focal_px=focal)
    k = cfg.camera_matrix
    frames = FrameProcessor()
    data = []
    for fp, img in render_sequence(cfg, sample(sweep(20.0, period_s=4.0))):
        res = frames.process(img, fp.t, k)
        data.append((frames.last_gray.copy(), res))
    times: dict[str, list[float]] = {'flow+pose': [], 'fusion': [], 'total': []}
    for _ in range(repeats):
        flows, fus = FlowProcessor(), HeadFusion()
        for gray, res in data:
            t0 = time.perf_counter()
            fl = flows.process(gray, res, k)
            t1 = time.perf_counter()
            fus.add(HOMOGRAPHY, homography_sample(res))
            fus.add(FLOW, flow_sample(fl))
            t2 = time.perf_counter()
            times['flow+pose'].append(t1 - t0)
            times['fusion'].append(t2 - t1)
            times['total'].append(t2 - t0)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=3, help='passes over the 4.5 s sweep')
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(f'OpenCV {cv2.__version__}, numpy {np.__version__}, single thread')
    print('| size | stage | median ms | p95 ms | target |')
    print('| --- | --- | --- | --- | --- |')
    for (w, h, f, target) in ((320, 240, 300.0, 1.0), (640, 480, 600.0, 3.0)):
        times = bench(w, h, f, args.repeats)
        for stage, ts in times.items():
            ms = np.array(ts) * 1e3
            tgt = f'<= {target:g} ms' if stage == 'total' else ''
            print(f'| {w}x{h} | {stage} | {statistics.median(ms):.3f} | '
                  f'{np.percentile(ms, 95):.3f} | {tgt} |')


if __name__ == '__main__':
    main()
