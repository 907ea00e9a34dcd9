"""Face-loss stop timing of the real kinematic_node + dynamic_node on the Eq. 29 chair.

Run by hand: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=<free id>
.venv/bin/python bench/control_stop_timing.py [--repeats 5]``. Drives forward and left, then the
face goes silent (no /headchair/head) or invalid, and prints the time from the last valid pose to
the first exactly-zero /cmd_vel (the safety bound: 0.3 s). Reuses the graph-test rig.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import os
import statistics
import sys
from pathlib import Path

import rclpy
from rclpy.context import Context

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=5)
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    root = _load('root_conftest', ROOT / 'conftest.py')
    rigmod = _load('control_rig', ROOT / 'headchair_control' / 'test' / 'conftest.py')
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    spinner = root.Spinner(ctx)
    try:
        g = rigmod.Graph(spinner, {'calibration_duration': 0.4}, {})
        results = {'silent': [], 'invalid': []}
        for _ in range(args.repeats):
            for loss in results:
                g.arm()
                g.head(math.radians(10), math.radians(15), seconds=1.2)
                g.rig.head = None if loss == 'silent' else (math.nan, math.nan, False)
                last = g.rig.last_valid_pub
                spinner.spin_for(0.5)
                zero = next(t for t, u, w in g.rig.cmds_since(last) if u == 0.0 and w == 0.0)
                results[loss].append(zero - last)
                g.head(0.0, 0.0, seconds=0.3)
        for loss, xs in results.items():
            print(f'{loss:8s} face loss -> /cmd_vel zero: median {statistics.median(xs):.3f} s, '
                  f'max {max(xs):.3f} s over {len(xs)} runs (limit 0.300 s)')
    finally:
        spinner.close()
        rclpy.shutdown(context=ctx)


if __name__ == '__main__':
    main()
