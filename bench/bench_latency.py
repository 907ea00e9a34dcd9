#!/usr/bin/env python3
"""Latency and load of the headchair graph across separate processes, run by hand.

    .venv/bin/python bench/bench_latency.py                 # 320x240 and 640x480, 20 s each
    .venv/bin/python bench/bench_latency.py --sizes 640x480 --seconds 60
    .venv/bin/python bench/bench_latency.py --soak 1800     # 30 min: memory growth, drops

How: the driving sequence is rendered once per size into a bag (frames + camera_info), then
scripts/graph.sh runs vision_node, fusion_node, kinematic_node, dynamic_node and sim_node, each
in its own process with the Fast DDS shared-memory profile, while headchair_replay (another
process) publishes the frames at 30 fps with their stamps moved to the time of publishing.
This process subscribes to the frames and to what the graph derives from them, and matches
stamps: frame -> /headchair/head carrying that stamp, and frame -> the first
/headchair/cmd_vel_stamped carrying it (the dynamic controller's output for that frame). A
frame with no /headchair/head is a dropped frame. CPU and RSS per node come from /proc.
Latencies include one DDS hop to this probe, as any consumer of those topics would see.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NODES = ('vision_node', 'fusion_node', 'kinematic_node', 'dynamic_node', 'sim_node')
_NS = 1_000_000_000
WARM_UP_S = 120.0    # soak: memory growth is measured after this (allocator and caches settle)


def render_bag(path: Path, width: int, height: int, fps: float) -> int:
    """Write the rendered driving sequence at ``width``x``height`` as a bag; return frames."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import CameraInfo, Image
    from headchair_vision.core.render import RenderConfig
    from headchair_vision.core.sequences import render_sequence, sequence
    from headchair_sim.experiments.bagwriter import BagRecorder
    from headchair_sim.experiments.typestore import build_typestore

    cfg = RenderConfig(width=width, height=height, focal_px=300.0 * width / 320)
    info = CameraInfo(width=width, height=height, distortion_model='plumb_bob',
                      d=[0.0] * 5, k=cfg.camera_matrix.ravel().tolist())
    t0 = 1_700_000_000 * _NS
    with BagRecorder(path, build_typestore()) as rec:
        rec.add_topic('/camera/image_raw', 'sensor_msgs/msg/Image')
        rec.add_topic('/camera/camera_info', 'sensor_msgs/msg/CameraInfo')
        n = 0
        for fp, img in render_sequence(cfg, sequence('driving', fps)):
            t = t0 + int(round(fp.t * _NS))
            msg = Image(height=height, width=width, encoding='bgr8', step=width * 3,
                        data=img.tobytes())
            msg.header.frame_id = info.header.frame_id = 'camera'
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, _NS)
            info.header.stamp = msg.header.stamp
            rec.write('/camera/image_raw', serialize_message(msg), t)
            rec.write('/camera/camera_info', serialize_message(info), t)
            n += 1
    return n


class Probe:
    """Receive times of frames, fused poses and stamped commands, keyed by frame stamp (ns)."""

    def __init__(self, context: object) -> None:
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import TwistStamped
        from headchair_msgs.msg import FaceFeatures, HeadAngles
        from sensor_msgs.msg import Image
        from headchair_sim.experiments.replay import header_stamp_ns

        self.node = Node('bench_probe', context=context)
        self.frames: Dict[int, int] = {}
        self.head: Dict[int, int] = {}
        self.cmd: Dict[int, int] = {}
        self.features: Dict[int, int] = {}
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        clock = time.time_ns
        self.node.create_subscription(
            Image, '/camera/image_raw',
            lambda raw: self.frames.setdefault(header_stamp_ns(raw), clock()), reliable, raw=True)
        self.node.create_subscription(
            HeadAngles, '/headchair/head',
            lambda raw: self.head.setdefault(header_stamp_ns(raw), clock()), reliable, raw=True)
        self.node.create_subscription(
            FaceFeatures, '/headchair/features',
            lambda raw: self.features.setdefault(header_stamp_ns(raw), clock()), reliable,
            raw=True)
        self.node.create_subscription(
            TwistStamped, '/headchair/cmd_vel_stamped',
            lambda raw: self.cmd.setdefault(header_stamp_ns(raw), clock()), reliable, raw=True)

    def matched(self, table: Dict[int, int], tolerance_ns: int = 1_000_000) -> Dict[int, int]:
        """Frame stamp -> first receive time of a message whose stamp is that frame's.

        Stamps should match exactly; a stage that rounds them (through float seconds) is still
        matched to the nearest frame within ``tolerance_ns``, and counted by ``inexact``.
        """
        frames = np.array(sorted(self.frames), dtype=np.int64)
        out: Dict[int, int] = {}
        self.inexact = 0
        if frames.size == 0:
            return out
        for stamp, recv in sorted(table.items(), key=lambda kv: kv[1]):
            i = int(np.clip(np.searchsorted(frames, stamp), 1, frames.size - 1))
            j = i if abs(frames[i] - stamp) < abs(frames[i - 1] - stamp) else i - 1
            if abs(int(frames[j]) - stamp) <= tolerance_ns:
                self.inexact += frames[j] != stamp
                out.setdefault(int(frames[j]), recv)
        return out

    def latencies(self, table: Dict[int, int]) -> np.ndarray:
        """ms from each frame's stamp to the first message carrying it."""
        m = self.matched(table)
        return np.array([(m[s] - s) / 1e6 for s in self.frames if s in m])


def proc_sample(pid: int) -> Tuple[float, float]:
    """(CPU seconds used so far, resident MB) of a process, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    rss = next(int(line.split()[1]) for line in Path(f'/proc/{pid}/status').read_text()
               .splitlines() if line.startswith('VmRSS:')) / 1024
    return cpu, rss


def start_graph(bag: Path, log_dir: Path, domain: int, loop: bool) -> subprocess.Popen:
    """graph.sh with the control chain and sim_node, plus headchair_replay of ``bag``."""
    replay = [str(ROOT / '.venv/bin/headchair_replay'), str(bag), '--wait-subscribers', '30',
              '--wait-for', '/camera/image_raw:2'] + (['--loop'] if loop else [])
    return subprocess.Popen(
        ['bash', str(ROOT / 'scripts/graph.sh'), '--domain', str(domain), '--chair', 'sim',
         '--only', ','.join(NODES), '--log-dir', str(log_dir),
         '--extra', 'exec ' + ' '.join(replay)],
        stderr=subprocess.PIPE, text=True, start_new_session=True)


def node_pids(graph: subprocess.Popen, n: int, timeout: float = 30.0) -> Dict[str, int]:
    """Names -> pids from graph.sh's 'started NAME (pid N)' lines."""
    pids: Dict[str, int] = {}
    deadline = time.monotonic() + timeout
    while len(pids) < n and time.monotonic() < deadline:
        line = graph.stderr.readline()
        m = re.search(r'started (\S+) \(pid (\d+)\)', line)
        if m:
            pids[m.group(1).replace('extra0', 'headchair_replay')] = int(m.group(2))
        elif 'not installed' in line:
            n -= 1
            print(line.strip(), file=sys.stderr)
    threading.Thread(target=lambda: [None for _ in graph.stderr], daemon=True).start()
    return pids


def percentiles(ms: np.ndarray) -> str:
    if ms.size == 0:
        return '| n/a | n/a | n/a | 0 |'
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return f'| {p50:.1f} | {p95:.1f} | {p99:.1f} | {ms.size} |'


def run_size(width: int, height: int, seconds: float, soak: float, domain: int,
             work: Path) -> List[str]:
    """Bench one image size; returns markdown table rows."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    bag = work / f'frames_{width}x{height}'
    frames = render_bag(bag, width, height, 30.0)
    duration = soak or seconds
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    executor = SingleThreadedExecutor(context=ctx)
    probe = Probe(ctx)
    executor.add_node(probe.node)
    graph = start_graph(bag, work / f'logs_{width}x{height}', domain, loop=True)
    samples: Dict[str, List[Tuple[float, float, float]]] = {}
    try:
        pids = node_pids(graph, len(NODES) + 1)
        deadline = time.monotonic() + 60
        while not probe.frames and time.monotonic() < deadline and graph.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        start = time.monotonic()
        next_sample = start
        while time.monotonic() - start < duration and graph.poll() is None:
            executor.spin_once(timeout_sec=0.01)
            if time.monotonic() >= next_sample:
                next_sample += 10.0 if soak else 1.0
                for name, pid in pids.items():
                    try:
                        samples.setdefault(name, []).append(
                            (time.monotonic() - start, *proc_sample(pid)))
                    except (OSError, StopIteration):
                        pass
    finally:
        os.killpg(graph.pid, signal.SIGTERM)
        graph.wait(timeout=30)
        executor.shutdown()
        probe.node.destroy_node()
        rclpy.shutdown(context=ctx)
    size = f'{width}x{height}'
    feats = probe.latencies(probe.features)
    head = probe.latencies(probe.head)
    inexact = probe.inexact
    cmd = probe.latencies(probe.cmd)
    heads = probe.matched(probe.head)
    settled = max(probe.frames, default=0) - _NS // 2     # the last 0.5 s may still be in flight
    dropped = sum(1 for s in probe.frames if s < settled and s not in probe.features)
    no_pose = sum(1 for s in probe.frames if s < settled and s not in heads)
    if inexact:
        print(f"{size}: WARNING {inexact} /headchair/head stamps differ from their frame's "
              '(matched within 1 ms)', file=sys.stderr)
    rows = [f'| {size} | frame -> /headchair/features (vision) {percentiles(feats)}',
            f'| {size} | frame -> /headchair/head (fused) {percentiles(head)}',
            f'| {size} | frame -> first /cmd_vel (cmd_vel_stamped) {percentiles(cmd)}']
    print(f'{size}: {len(probe.frames)} frames received by the probe ({frames} per loop), '
          f'{dropped} not processed by vision_node (dropped), {no_pose} without a fused pose '
          '(the face-loss segment has none)', file=sys.stderr)
    loads = []
    for name, s in sorted(samples.items()):
        if len(s) < 2:
            continue
        t, cpu, rss = np.array(s).T
        line = (f'| {size} | {name} | {100 * (cpu[-1] - cpu[0]) / (t[-1] - t[0]):.0f} % | '
                f'{np.median(rss):.0f} MB |')
        if soak:
            warm = t >= min(WARM_UP_S, t[-1] / 2)      # caches, JIT-free but lazy imports
            slope = np.polyfit(t[warm], rss[warm], 1)[0] * 3600 if warm.sum() > 1 else np.nan
            line += f' {rss[-1] - rss[warm][0]:+.1f} MB | {slope:+.1f} MB/h |'
        loads.append(line)
    if soak:
        loads.append(f'| {size} | dropped frames | {dropped} of {len(probe.frames)} | | | |')
    return rows + ['LOAD'] + loads


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--sizes', nargs='+', default=['320x240', '640x480'])
    parser.add_argument('--seconds', type=float, default=20.0, help='measuring time per size')
    parser.add_argument('--soak', type=float, default=0.0, metavar='S',
                        help='soak for S seconds (e.g. 1800): memory growth and dropped frames')
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0)))
    ns = parser.parse_args()
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(ROOT / 'scripts/fastdds_shm.xml')
    work = Path(tempfile.mkdtemp(prefix='headchair-bench-'))
    lat = ['| size | path | p50 (ms) | p95 (ms) | p99 (ms) | n |', '|---|---|---|---|---|---|']
    load = ['| size | node | CPU | RSS |' +
            (f' RSS growth after {WARM_UP_S:.0f} s | slope |' if ns.soak else ''),
            '|---|---|---|---|' + ('---|---|' if ns.soak else '')]
    try:
        for size in ns.sizes:
            w, h = (int(v) for v in size.split('x'))
            rows = run_size(w, h, ns.seconds, ns.soak, ns.domain, work)
            cut = rows.index('LOAD')
            lat += rows[:cut]
            load += rows[cut + 1:]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print('\n'.join(lat))
    print()
    print('\n'.join(load))
    return 0


if __name__ == '__main__':
    sys.exit(main())
