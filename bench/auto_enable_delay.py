#!/usr/bin/env python3
"""The demo's auto-enable delay: first frame with both eyes -> gate ACTIVE, over several runs.

    .venv/bin/python bench/auto_enable_delay.py              # 3 runs of ./run.sh
    .venv/bin/python bench/auto_enable_delay.py --runs 5 --keep /tmp/aed

Each run is the default `./run.sh` (rendered drive, emulated chair, auto-enable) on its own
ROS domain; the steps are read from its bag (headchair_sim.experiments.autoenable_timing): vision
calibrated, the first valid fused pose, control calibrated, the gate ACTIVE, in seconds after
the first frame with both eyes. The target is 1.5 s for ACTIVE (docs/calibration.md, "Demo
timing"); the tests only require ACTIVE inside the script's 4 s neutral hold. Wall-clock figures:
run it on an otherwise idle machine, and say what else ran when quoting them.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from headchair_sim.experiments.autoenable_timing import STEPS, auto_enable_steps
from headchair_sim.experiments.series import load_experiment

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 1.5


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--runs', type=int, default=3, help='how many ./run.sh runs (default 3)')
    p.add_argument('--domain', type=int, default=91, help='ROS_DOMAIN_ID of the runs')
    p.add_argument('--keep', type=Path, default=None, help='keep each run folder under this one')
    a = p.parse_args()
    base = a.keep or Path(tempfile.mkdtemp(prefix='auto_enable_delay_'))
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    rows = []
    print('| run | ' + ' | '.join(STEPS) + ' |\n|---|' + '---|' * len(STEPS))
    for i in range(1, a.runs + 1):
        out = base / f'run{i}'
        done = subprocess.run([str(ROOT / 'run.sh'), '--out', str(out), '--duration', '60'],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        steps = auto_enable_steps(load_experiment(out / 'bag')) if done.returncode == 0 else None
        if steps is None:
            print(f'| {i} | run failed or no eyes (exit {done.returncode}): {out} |')
            continue
        rows.append([steps[k] for k in STEPS])
        print(f'| {i} | ' + ' | '.join(f'{v:.3f}' for v in rows[-1]) + ' |', flush=True)
    if a.keep is None:
        shutil.rmtree(base, ignore_errors=True)
    if not rows:
        return 1
    active = np.array(rows)[:, -1]
    print(f'\ngate ACTIVE: median {np.median(active):.2f} s, max {np.max(active):.2f} s over '
          f'{len(active)} run(s); target <= {TARGET_S} s: '
          f'{"met" if np.max(active) <= TARGET_S else "MISSED"}; load average '
          f'{os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
