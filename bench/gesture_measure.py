#!/usr/bin/env python3
"""The eye-closure arm/disarm gesture over many rendered conditions (docs/people.md), run by hand.

Deliberate gestures (``eye_gestures``) and every driving/sweep/face sequence, each under several
backgrounds, noise levels, JPEG, gamma, seeds and the 640x480 camera, through the real vision
pipeline; prints detections, false completions and the minutes of non-gesture material covered.
Usage: .venv/bin/python bench/gesture_measure.py [--quick]
"""
from __future__ import annotations

import itertools
import sys
import time

from headchair_panel.gesture_eval import measure

GESTURES = ('eye_gestures',)
NOT_GESTURES = ('driving', 'sweep', 'sweep_pitch', 'static', 'lighting', 'face_loss',
                'closed_eyes', 'helper_drive')
CONDITIONS = [
    {},
    dict(noise_sigma=5.0, jpeg_quality=60),
    dict(background='noisy', noise_sigma=3.0, seed=1),
    dict(background='plain', gamma=1.3, seed=2),
    dict(noise_sigma=8.0, jpeg_quality=50, seed=3),
    dict(width=640, height=480, focal_px=600.0, noise_sigma=4.0, seed=4),
]


def main() -> None:
    conditions = CONDITIONS[:2] if '--quick' in sys.argv else CONDITIONS
    made = found = false = 0
    minutes = 0.0
    for name, cond in itertools.product(GESTURES + NOT_GESTURES, conditions):
        t0 = time.monotonic()
        out = measure(name, **cond)
        hits = sum(d is not None for d in out.detected)
        made, found, false = made + len(out.gestures), found + hits, false + len(out.false)
        if name not in GESTURES:
            minutes += out.seconds / 60.0
        print(f'{name:13s} {str(cond):70s} {out.seconds:6.1f} s  gestures {hits}/'
              f'{len(out.gestures)}  false {len(out.false)}  ({time.monotonic() - t0:.0f} s)',
              flush=True)
    print(f'detected {found}/{made} deliberate gestures ({100.0 * found / max(made, 1):.1f} %); '
          f'{false} false completions; {minutes:.1f} min of non-gesture material')


if __name__ == '__main__':
    main()
