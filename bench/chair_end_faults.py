#!/usr/bin/env python3
"""Chair-end fault timings, repeated (run by hand; prints the table of docs/safety-chair.md).

Runs headchair_sim/test/test_chair_end_faults.py (real driver_node and chair_emulator processes
over a pty) with every case repeated ``--repeats`` times and prints, per case, the median and
the maximum time to an exact, holding zero at the emulator, with the load average the numbers
were measured under.

Usage: .venv/bin/python bench/chair_end_faults.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--repeats', type=int, default=5)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        table = os.path.join(tmp, 'table.json')
        env = dict(os.environ, HEADCHAIR_FAULT_REPEATS=str(args.repeats),
                   HEADCHAIR_FAULT_TABLE=table)
        load_before = os.getloadavg()
        rc = subprocess.call([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                              str(ROOT / 'headchair_sim/test/test_chair_end_faults.py')],
                             cwd=ROOT, env=env)
        load_after = os.getloadavg()
        if not os.path.exists(table):
            print('no measurements (the suite failed before any case finished)')
            return 1
        with open(table) as f:
            results = json.load(f)
    print(f'\nload average (1 min) {load_before[0]:.1f} before, {load_after[0]:.1f} after; '
          f'{os.cpu_count()} cores; suite exit status {rc}\n')
    print('| fault (while driving 0.2 m/s, 0.3 rad/s) | n | median (s) | max (s) |')
    print('|---|---|---|---|')
    for case, values in results.items():
        print(f'| {case} | {len(values)} | {statistics.median(values):.3f} | '
              f'{max(values):.3f} |')
    return rc


if __name__ == '__main__':
    sys.exit(main())
