#!/usr/bin/env python3
"""The graph on one computer vs split across two (network namespaces), run by hand as root.

    .venv/bin/python bench/bench_two_hosts.py                     # every configuration once
    .venv/bin/python bench/bench_two_hosts.py --only angles@20 images@20
    .venv/bin/python bench/bench_two_hosts.py --size 640x480   # the sequence as a 640x480 video

Each configuration runs the rendered driving sequence (30 fps, ~21 s) through the real
graph.sh parts and link_node relays, with a probe on the chair computer that matches camera
stamps: camera frame -> first stage on the chair computer (the link hop), -> fused head pose,
-> the first command stamped with that frame. Frames lost: frames of the sequence whose stamp
never reached the chair computer's first stage. Link bandwidth: bytes the camera computer's
interface sent during the run (the split's topics, heartbeats, discovery and DDS
acknowledgements), per frame of the sequence, over the run's time, and at the sequence's 30 fps
(the run itself is longer on a loaded machine, where the rendered camera falls behind).
``@20``: tc htb at 20 Mbit/s on both directions of the camera computer's cable, like a busy
Wi-Fi. One machine clock serves both "computers".
"""
from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'headchair_link'))

from headchair_link.hosts.analysis import (drive_pattern, frames_lost, hops,  # noqa: E402
                                           pattern_ok, script_frames)
from headchair_link.hosts.netns import Network  # noqa: E402
from headchair_link.hosts.split import SplitRun  # noqa: E402

CONFIGS = {'one host': (None, None), 'angles': ('angles', None), 'images': ('images', None),
           'angles@20': ('angles', 20), 'images@20': ('images', 20)}
ANGLES = ('homography', 'head', 'cmd_stamped')
STAGES = {None: ANGLES, 'angles': ANGLES,
          'images': ('jpeg', 'homography', 'head', 'cmd_stamped')}


def render_video(work: pathlib.Path, size: str) -> str:
    """The driving sequence at ``size`` as an MJPG video (camera_node plays it at 30 fps)."""
    width, height = (int(v) for v in size.split('x'))
    video = work / f'driving_{size}.avi'
    subprocess.run([sys.executable, '-m', 'headchair_vision.render_cli', 'driving', str(video),
                    str(work / 'driving.csv'), '--width', str(width), '--height', str(height),
                    '--focal-px', str(0.9375 * width)], check=True)
    return str(video)


def one(name: str, work: pathlib.Path, source: str) -> dict:
    """Run one configuration; its hops, frames lost, bandwidth and drive pattern."""
    split, mbit = CONFIGS[name]
    with Network(['vision', 'chair']) as net:
        if mbit:
            net.limit('vision', mbit)
        run = SplitRun(net, work / name.replace(' ', '_').replace('@', '_'), split=split,
                       source=source)
        try:
            run.start()
            before, t0 = net.bytes_sent('vision'), time.monotonic()
            run.procs[-1].wait(timeout=240)
            after, seconds = net.bytes_sent('vision'), time.monotonic() - t0
            time.sleep(1.5)
            probe = run.probe()
        finally:
            run.stop()
    stages = STAGES[split]
    pattern = drive_pattern(probe)
    sent = after['tx'] - before['tx']
    return {'hops': hops(probe, stages), 'lost': frames_lost(probe, stages[0]),
            'kb_frame': sent / script_frames() / 1e3 if split else 0.0,
            'mbit': 8 * sent / seconds / 1e6 if split else 0.0,
            'mbit30': 8 * sent / (script_frames() / 30.0) / 1e6 if split else 0.0,
            'load': os.getloadavg()[0],
            'pattern': pattern_ok(pattern) or 'forward, left, straight, right, stop'}


def main() -> None:
    """Run the configurations and print one Markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--only', nargs='+', choices=sorted(CONFIGS), default=list(CONFIGS))
    parser.add_argument('--size', default='render', help='render (the built-in 320x240 '
                        'render of camera_node) or WxH: the sequence rendered to a video of '
                        'that size')
    ns = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_two_hosts.') as tmp:
        source = 'render' if ns.size == 'render' else render_video(pathlib.Path(tmp), ns.size)
        for name in ns.only:
            r = one(name, pathlib.Path(tmp), source)
            rows.append((name, r))
            print(name, r, file=sys.stderr, flush=True)
    print('| configuration | hop | p50 ms | p99 ms | n | frames lost | link kB/frame | '
          'link Mbit/s (run; at 30 fps) | load | chair |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for name, r in rows:
        for i, (hop, (p50, p99, n)) in enumerate(r['hops'].items()):
            tail = (f"{r['lost']} | {r['kb_frame']:.2f} | {r['mbit']:.2f}; {r['mbit30']:.2f} | "
                    f"{r['load']:.0f} | {r['pattern'].split(':')[0]}" if i == 0 else ' | | | | ')
            print(f'| {name if i == 0 else ""} | {hop} | {p50:.1f} | {p99:.1f} | {n} | {tail} |')


if __name__ == '__main__':
    main()
