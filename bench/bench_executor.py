#!/usr/bin/env python3
"""CPU of one node process per executor (run by hand; prints numbers).

A node shaped like the control stages (dynamic_node: a 50 Hz control timer and three
subscriptions at 50, 50 and 20 Hz; here a 50 Hz timer publishing to two own subscriptions plus a
20 Hz topic) spins in its own process through headchair_common.process, once per executor
(HEADCHAIR_EXECUTOR=events, the default, and =single, rclpy's Python SingleThreadedExecutor).
Each prints its process CPU over the window (getrusage), the callbacks it ran and the CPU per
callback. Why it matters: on the 2-core reference machine the whole graph starved under the
Python executor (docs/setup.md, "Executors").

Usage: .venv/bin/python bench/bench_executor.py [--seconds 10]
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time


def _child(seconds: float) -> None:
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Float64

    from headchair_common.process import make_executor, ros_process, spin_until

    with ros_process():
        node = Node('bench_executor')
        count = [0]
        fast = node.create_publisher(Float64, 'bench/fast', 10)
        slow = node.create_publisher(Float64, 'bench/slow', 10)
        for topic in ('bench/fast', 'bench/fast', 'bench/slow'):
            node.create_subscription(Float64, topic, lambda _m: count.__setitem__(0, count[0] + 1),
                                     10)
        node.create_timer(0.02, lambda: fast.publish(Float64(data=1.0)))
        node.create_timer(0.05, lambda: slow.publish(Float64(data=1.0)))
        executor = make_executor()
        executor.add_node(node)
        warm = time.monotonic() + 2.0
        spin_until(executor, lambda: time.monotonic() > warm)
        r0, t0, c0 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic(), count[0]
        spin_until(executor, lambda: time.monotonic() > t0 + seconds)
        r1, wall = resource.getrusage(resource.RUSAGE_SELF), time.monotonic() - t0
        cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
        callbacks = (count[0] - c0) + wall * 70.0           # subscriptions + the two timers
        print(f'{os.environ["HEADCHAIR_EXECUTOR"]:>7}: CPU {100 * cpu / wall:5.1f} % of a core, '
              f'{callbacks / wall:5.0f} callbacks/s, {1e3 * cpu / callbacks:.2f} ms CPU per '
              f'callback', flush=True)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--child', action='store_true', help=argparse.SUPPRESS)
    ns = parser.parse_args()
    if ns.child:
        _child(ns.seconds)
        return
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '91'))
    for choice in ('events', 'single'):
        subprocess.run([sys.executable, __file__, '--child', '--seconds', str(ns.seconds)],
                       env=dict(env, HEADCHAIR_EXECUTOR=choice), check=True)


if __name__ == '__main__':
    main()
