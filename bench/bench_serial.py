#!/usr/bin/env python3
"""Benchmark the chair serial link over a real pty (run by hand; prints numbers).

1. Command -> telemetry round trip: a CMD_VEL with SEQ s is written to chair_emulator's pty and
   timed until the first TELEMETRY whose last_cmd_seq == s comes back. Includes the wait for the
   chair's 50 Hz telemetry tick, i.e. what the driver actually experiences.
2. HELLO -> HELLO_ACK round trip: the chair answers at once, so this is pty + parsing cost only.
3. driver_node CPU at 50 Hz: driver_node + chair_emulator processes, /cmd_vel at 20 Hz from this
   script; CPU time of each process from /proc/<pid>/stat over the measuring window.

Usage: .venv/bin/python bench/bench_serial.py [--seconds 10]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import serial

from headchair_driver.core import (CHAIR_TO_HOST, CmdVel, FrameParser, Hello, HelloAck, Telemetry,
                                   decode, encode)

BIN = os.path.join(os.path.dirname(os.path.abspath(sys.executable)), '')
TICKS = os.sysconf('SC_CLK_TCK')


def _start_emulator(link: str) -> subprocess.Popen:
    proc = subprocess.Popen([BIN + 'chair_emulator', '--link', link], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    if not line.startswith('READY '):
        raise RuntimeError(f'chair_emulator did not start: {line!r}')
    return proc


def _wait_for(ser: serial.Serial, parser: FrameParser, pred, timeout: float = 1.0):
    deadline = time.perf_counter() + timeout
    while time.perf_counter() < deadline:
        for f in parser.feed(ser.read(max(1, ser.in_waiting))):
            msg = decode(f)
            if pred(msg):
                return msg, time.perf_counter()
    raise TimeoutError('no answer from the chair')


def _pct(xs) -> str:
    a = np.asarray(xs) * 1e3
    return (f'p50 {np.percentile(a, 50):6.2f} ms  p99 {np.percentile(a, 99):6.2f} ms  '
            f'max {a.max():6.2f} ms  (n={len(a)})')


def bench_round_trip(link: str, n: int) -> None:
    with serial.Serial(link, 115200, timeout=0.002) as ser:
        parser = FrameParser(CHAIR_TO_HOST)
        hello = []
        for i in range(n // 5):
            t0 = time.perf_counter()
            ser.write(encode(Hello(), i & 0xFF))
            _, t1 = _wait_for(ser, parser, lambda m: isinstance(m, HelloAck))
            hello.append(t1 - t0)
        cmd = []
        for i in range(n):
            seq = (i + 1) & 0xFF
            t0 = time.perf_counter()
            ser.write(encode(CmdVel(0.3, 0.1), seq))
            _, t1 = _wait_for(ser, parser,
                              lambda m: isinstance(m, Telemetry) and m.last_cmd_seq == seq)
            cmd.append(t1 - t0)
            time.sleep(max(0.0, 0.02 - (time.perf_counter() - t0)))  # 50 Hz like the driver
    print(f'HELLO -> HELLO_ACK round trip:        {_pct(hello)}')
    print(f'CMD_VEL -> TELEMETRY(ack) round trip: {_pct(cmd)}')


def _cpu_seconds(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def bench_driver_cpu(link: str, seconds: float) -> None:
    import rclpy
    from geometry_msgs.msg import Twist
    from headchair_msgs.msg import ChairState
    from rclpy.node import Node

    driver = subprocess.Popen([BIN + 'driver_node', '--ros-args', '-p', f'port:={link}'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('bench_serial')
    pub = node.create_publisher(Twist, '/cmd_vel', 10)
    states: list = []
    node.create_subscription(ChairState, '/headchair/chair_state',
                             lambda m: states.append(m.link_state), 100)

    def publish() -> None:
        msg = Twist()
        msg.linear.x, msg.angular.z = 0.3, 0.1
        pub.publish(msg)

    node.create_timer(0.05, publish)
    try:
        deadline = time.monotonic() + 20.0
        while not (states and states[-1] == ChairState.LINK_CONNECTED):
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise TimeoutError('driver never connected')
        end = time.monotonic() + 2.0
        while time.monotonic() < end:  # warm-up
            rclpy.spin_once(node, timeout_sec=0.05)
        c0, n0, w0 = _cpu_seconds(driver.pid), len(states), time.monotonic()
        while time.monotonic() < w0 + seconds:
            rclpy.spin_once(node, timeout_sec=0.05)
        c1, n1, w1 = _cpu_seconds(driver.pid), len(states), time.monotonic()
        print(f'driver_node CPU at 50 Hz: {100 * (c1 - c0) / (w1 - w0):.1f} % of one core '
              f'({(n1 - n0) / (w1 - w0):.1f} ChairState/s received)')
    finally:
        driver.send_signal(signal.SIGINT)
        driver.wait(timeout=5)
        node.destroy_node()
        rclpy.shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=10.0, help='CPU measuring window (s)')
    ap.add_argument('--samples', type=int, default=500, help='round trips to time')
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '97')
    with tempfile.TemporaryDirectory() as tmp:
        link = os.path.join(tmp, 'chair')
        emu = _start_emulator(link)
        try:
            bench_round_trip(link, args.samples)
            e0, t0 = _cpu_seconds(emu.pid), time.monotonic()
            bench_driver_cpu(link, args.seconds)
            print(f'chair_emulator CPU (same window + start-up): '
                  f'{100 * (_cpu_seconds(emu.pid) - e0) / (time.monotonic() - t0):.1f} %'
                  ' of one core')
        finally:
            emu.send_signal(signal.SIGTERM)
            emu.wait(timeout=5)


if __name__ == '__main__':
    main()
