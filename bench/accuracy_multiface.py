#!/usr/bin/env python3
"""headchair_estimate on the multi-face 3D-head ground truth: per face and pooled, run by hand.

Renders every face of core.faces on the curved 3D head (core.head3d) in the scripts and cameras
of core.gt_cases, runs the headchair_estimate command line on each rendered folder exactly as a
user would (frames, --fps, the camera's --focal-px/--cx/--cy), and prints the markdown table of
docs/accuracy.md: β_p and fused β MAE / max for |β| ≤ 20°, α sign agreement for |α| ≥ 5°,
estimates on face-visible frames, estimates without a face, frames valid but > 10° off, and the
tracked eye positions against the true iris centres.

Usage: .venv/bin/python bench/accuracy_multiface.py [--quick] [--faces a,b] [--cases] [--keep DIR]
       .venv/bin/python bench/accuracy_multiface.py --test-set   (the tests' set, xfail values)
       .venv/bin/python bench/accuracy_multiface.py --other-cameras   (cameras no set uses)
       .venv/bin/python bench/accuracy_multiface.py --lit   (a key light beside the camera)
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

import cv2

from headchair_vision.core.faces import FACES
from headchair_vision.core.gt_cases import (FULL_SCRIPTS, QUICK_SCRIPTS, accuracy_test_set,
                                            geometry_cases, lit_cases, multiface_cases,
                                            other_camera_cases)
from headchair_vision.core.gt_eval import (TARGETS, evaluate_case, meets, per_face,
                                           pooled_by_face, table)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--quick', action='store_true', help='3 scripts per face instead of 5')
    p.add_argument('--faces', default=','.join(FACES), help='comma-separated face names')
    p.add_argument('--cases', action='store_true', help='also print one row per case')
    p.add_argument('--no-geometry', action='store_true', help='skip the pivot / IPD rows')
    p.add_argument('--subprocess', action='store_true',
                   help='run the installed console script (no eye-position column)')
    p.add_argument('--keep', type=pathlib.Path, default=None,
                   help='keep the rendered frames, truth and estimate CSVs under this folder')
    p.add_argument('--test-set', action='store_true',
                   help='score the small set of test_multiface_accuracy.py and list the targets '
                        'it misses (the values of its xfail marks)')
    p.add_argument('--other-cameras', action='store_true',
                   help='mixed_short, sweep_first_frame, driving and pitch on the cameras and '
                        'heads no other set uses (gt_cases.OTHER_CAMERAS), one row per case')
    p.add_argument('--lit', action='store_true',
                   help='mixed_short and sweep_first_frame under a key light beside the camera '
                        '(gt_cases.KEY_LIGHTS), one row per case, then per face and pooled')
    p.add_argument('--estimate-args', default='',
                   help='extra arguments for headchair_estimate, e.g. "--neutral first"')
    a = p.parse_args()
    cv2.setNumThreads(1)
    faces = [f for f in a.faces.split(',') if f]
    extra = a.estimate_args.split()
    t0 = time.monotonic()
    if a.test_set:
        return test_set(extra)
    if a.other_cameras or a.lit:
        cases = other_camera_cases(faces) if a.other_cameras else lit_cases(faces)
        folder = 'other-cameras' if a.other_cameras else 'lit'
        scores = []
        for i, case in enumerate(cases):
            work = a.keep / f'{folder}-{i:02d}' if a.keep else None
            scores.append(evaluate_case(case, work, extra, a.subprocess))
            print(table([scores[-1]]).splitlines()[-1], flush=True)
        pooled = pooled_by_face(cases, scores)
        rows = list(pooled.values()) if a.lit else [pooled['pooled']]
        print('\n' + table(rows))
        return 0
    cases, every = [], []
    scripts = QUICK_SCRIPTS if a.quick else FULL_SCRIPTS
    for name in faces:
        for i, case in enumerate(multiface_cases([name], scripts)):
            work = a.keep / name.replace('/', '_') / str(i) if a.keep else None
            cases.append(case)
            every.append(evaluate_case(case, work, extra, a.subprocess))
            if a.cases:
                print(table([every[-1]]).splitlines()[-1], flush=True)
    print('\n' + table(list(pooled_by_face(cases, every).values())))
    if not a.no_geometry:
        geo = []
        for face in faces[:2]:
            for case in geometry_cases(face):
                geo.append(evaluate_case(case, None, extra, a.subprocess))
                geo[-1].name = case.name.split('/')[0] + ' ' + case.name.split('[')[-1][:-1]
        print('\n' + table(geo))
    print(f'\n{sum(s.frames for s in every)} frames, {time.monotonic() - t0:.0f} s '
          f'(loaded 2-core machine)', file=sys.stderr)
    return 0


def test_set(extra) -> int:
    """The tests' set: table, geometry table and the missed targets with measured values."""
    scores = per_face(accuracy_test_set(), extra)
    print(table(list(scores.values())))
    geo = {}
    for case in geometry_cases('astronaut', 'geometry_short', 10.0):
        s = evaluate_case(case, None, extra)
        s.name = case.name.split('[')[-1][:-1]
        geo[s.name] = s
    print('\n' + table(list(geo.values())))
    print('\nmissed targets (set, target): measured vs target')
    for group, keys in ((scores, list(TARGETS)), (geo, ['beta_p_max', 'beta_max'])):
        for name, s in group.items():
            for key in keys:
                ok, v = meets(key, s)
                if not ok:
                    _, _, bound, upper = TARGETS[key]
                    print(f"    ({name!r}, {key!r}): '{v:.3g} vs target "
                          f"{'<=' if upper else '>='} {bound:g}',")
    return 0


if __name__ == '__main__':
    sys.exit(main())
