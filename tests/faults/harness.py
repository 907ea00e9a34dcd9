"""The fault-injection rig: the real graph, one process per node, and a user who can be faulted.

Every node runs as its own process through ``scripts/graph.sh --only NODE`` (so one can be
killed, frozen and restarted while the others run); the chair end is driver_node -> pty ->
chair_probe (the real chair_emulator reporting every change of its wheel target on stdout). The
camera renders a head steered live through a pose file. The test process plays the user (pose
file, calibrate, enable) and the faults (signals, foreign publishers, bad values); it reads the
wheels from the probe with CLOCK_MONOTONIC, the clock every process shares.
"""
from __future__ import annotations

import collections
import math
import os
import pathlib
import signal
import statistics
import subprocess
import threading
import time
from typing import Callable, Dict, List, Optional, Tuple

ROOT = pathlib.Path(__file__).resolve().parents[2]
GRAPH = ROOT / 'scripts' / 'graph.sh'
PYTHON = ROOT / '.venv' / 'bin' / 'python'
UDP_PROFILE = pathlib.Path(__file__).with_name('fastdds_udp.xml')  # why: see the file
NODES = ('camera_node', 'vision_node', 'fusion_node', 'kinematic_node', 'dynamic_node',
         'driver_node')
POSE_TOPICS = ('headchair/pose/homography', 'headchair/pose/flow', 'headchair/head')
NEUTRAL, TURNED = (0.0, 0.0), (15.0, 0.0)   # (yaw, pitch) deg: turned left 15 deg -> omega > 0


class Wheels:
    """chair_probe's target history: (monotonic s, u, omega) at every change."""

    def __init__(self, run_dir: pathlib.Path, log: pathlib.Path) -> None:
        self.link = run_dir / 'chair.pty'
        self._log = open(log, 'w')
        self.proc = subprocess.Popen(
            [str(PYTHON), str(pathlib.Path(__file__).with_name('chair_probe.py')),
             '--link', str(self.link)], stdout=subprocess.PIPE, stderr=self._log, text=True)
        self.history: List[Tuple[float, float, float]] = [(time.monotonic(), 0.0, 0.0)]
        self._lock = threading.Lock()
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        assert self.ready.wait(20.0), 'chair_probe did not start'

    def _read(self) -> None:
        for line in self.proc.stdout:
            if line.startswith('READY'):
                self.ready.set()
            elif line.startswith('T '):
                _, t, u, w = line.split()
                with self._lock:
                    self.history.append((float(t), float(u), float(w)))

    def target(self) -> Tuple[float, float]:
        with self._lock:
            return self.history[-1][1:]

    def since(self, t0: float) -> List[Tuple[float, float, float]]:
        """Target changes after ``t0``, preceded by the target that held at ``t0``."""
        with self._lock:
            before = [h for h in self.history if h[0] <= t0]
            return [(t0, *before[-1][1:])] + [h for h in self.history if h[0] > t0]

    def first_stop(self, t0: float, lasting: float = 0.3) -> Optional[float]:
        """Start of the first exact zero target at or after ``t0`` that lasts ``lasting`` s.

        A shorter zero is not the stop a fault causes: the chair's own 80 ms command watchdog
        can zero the target when driver_node's serial thread stalls that long on a loaded host,
        and the next command resumes the user's turn (chair_firmware: no latch below its 0.5 s
        host timeout). A zero still held when the history ends counts.
        """
        rows = self.since(t0)
        for i, (t, u, w) in enumerate(rows):
            if u == 0.0 and w == 0.0:
                ends = next((r[0] for r in rows[i + 1:] if (r[1], r[2]) != (0.0, 0.0)), None)
                if ends is None or ends - t >= lasting:
                    return t
        return None

    def moved(self, a: float, b: float) -> bool:
        """Any non-zero target in [a, b]."""
        return any((u, w) != (0.0, 0.0) for t, u, w in self.since(a) if t <= b)

    def story(self, t0: float, b: float, before: float = 0.2) -> str:
        """The target changes from ``before`` s ahead of ``t0`` to ``b``, times relative to t0."""
        return ', '.join(f'{t - t0:+.3f} s ({u:.3f}, {w:.3f})'
                         for t, u, w in self.since(t0 - before) if t <= b)

    def signal(self, sig: int) -> None:
        self.proc.send_signal(sig)

    def close(self) -> None:
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(10.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self._log.close()


class Graph:
    """One graph.sh per node; each node can be killed, frozen and restarted on its own."""

    def __init__(self, domain: int, run_dir: pathlib.Path, pose_file: pathlib.Path) -> None:
        self.domain, self.run_dir = domain, run_dir
        self.logs = run_dir / 'logs'
        self.logs.mkdir(parents=True, exist_ok=True)
        self.pose_file = pose_file
        self.procs: Dict[str, subprocess.Popen] = {}
        self.pids: Dict[str, int] = {}

    def _args(self, node: str) -> List[str]:
        args = ['bash', str(GRAPH), '--domain', str(self.domain), '--only', node,
                '--log-dir', str(self.logs), '--run-dir', str(self.run_dir)]
        args += ['--chair', 'emulator' if node == 'driver_node' else 'none']
        # (vision_node never calibrates itself: a restarted one waits for the user)
        extra = {'camera_node': f'-p source:=pose-file:{self.pose_file} -p fps:=30.0'}.get(node)
        if extra:
            args += ['--node-args', f'{node}={extra}']
        return args

    def start(self, node: str, timeout: float = 30.0) -> int:
        env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=str(UDP_PROFILE))
        proc = subprocess.Popen(self._args(node), stderr=subprocess.PIPE, text=True, env=env)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if f'started {node}' in line:
                pid = int(line.rsplit('pid ', 1)[1].rstrip(')\n'))
                threading.Thread(target=self._keep_stderr, args=(node, proc),
                                 daemon=True).start()
                self.procs[node], self.pids[node] = proc, pid
                return pid
            if not line and proc.poll() is not None:
                break
        raise AssertionError(f'{node} did not start: {proc.stderr.read()[-500:]}')

    def _keep_stderr(self, node: str, proc: subprocess.Popen) -> None:
        """graph.sh's own lines (a node that died, and how) to logs/graph-NODE.err."""
        with open(self.logs / f'graph-{node}.err', 'a') as out:
            for line in proc.stderr:
                out.write(line)
                out.flush()

    def state(self, node: str) -> str:
        """'running', or how the node's graph.sh ended and what it said."""
        proc = self.procs.get(node)
        if proc is None:
            return 'not started'
        if proc.poll() is None:
            return 'running'
        err = self.logs / f'graph-{node}.err'
        said = err.read_text()[-200:].strip() if err.exists() else ''
        return f'graph.sh exited {proc.returncode}: {said}'

    def stacks(self, node: str, wait_s: float = 1.0) -> str:
        """Every thread's Python stack of a running node (SIGUSR1: faulthandler), from its log."""
        path = self.logs / f'{node}.log'
        if self.procs.get(node) is None or self.procs[node].poll() is not None:
            return f'{node}: {self.state(node)}'
        start = path.stat().st_size if path.exists() else 0
        os.kill(self.pids[node], signal.SIGUSR1)
        time.sleep(wait_s)
        with open(path, 'rb') as f:
            f.seek(start)
            return f'{node} stacks: ' + f.read().decode(errors='replace')[-3000:]

    def kill(self, node: str) -> None:
        os.kill(self.pids[node], signal.SIGKILL)
        self.procs[node].wait(20.0)

    def stop(self, node: str) -> None:
        self.pids.pop(node, None)
        proc = self.procs.pop(node, None)
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(20.0)
            except subprocess.TimeoutExpired:
                proc.kill()

    def signal(self, node: str, sig: int) -> None:
        os.kill(self.pids[node], sig)

    def log(self, node: str) -> str:
        path = self.logs / f'{node}.log'
        return path.read_text()[-1500:] if path.exists() else ''

    def close(self) -> None:
        for node in list(self.procs):
            self.stop(node)


class User:
    """The person in the chair, played from the test process: head pose, services, topics."""

    def __init__(self, context, pose_file: pathlib.Path) -> None:
        from headchair_msgs.msg import ControlStatus, HeadAngles
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from std_srvs.srv import SetBool, Trigger

        from headchair_common.qos import command_qos, latched_qos

        self.pose_file = pose_file
        self.node = Node('fault_user', context=context)
        self.gate: Optional[ControlStatus] = None
        # (monotonic s, state, activation, reason) at each change: a case's story when it fails
        self.gates: collections.deque = collections.deque(maxlen=400)
        self.head_valid_at = -1.0
        self.gate_at = self.head_at = -1.0
        self.node.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                      latched_qos())
        self.node.create_subscription(HeadAngles, 'headchair/head', self._on_head, command_qos())
        # What each stage said of the head lately, for diagnose(): which one stopped the chair
        self.poses: Dict[str, collections.deque] = {}
        for topic in POSE_TOPICS:
            self.poses[topic] = collections.deque(maxlen=120)
            self.node.create_subscription(HeadAngles, topic, self._keeper(topic), command_qos())
        self.clients = {
            'vision_calibrate': self.node.create_client(Trigger, 'headchair/vision/calibrate'),
            'calibrate': self.node.create_client(Trigger, 'headchair/calibrate'),
            'enable': self.node.create_client(SetBool, 'headchair/enable')}
        self._types = {'vision_calibrate': Trigger, 'calibrate': Trigger, 'enable': SetBool}
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        # Entities are created and destroyed from the test thread (a client replaced after a
        # lost request, a publisher): under a lock, never while the ROS thread spins; and a dead
        # ROS thread fails the case that notices it rather than leaving every later case reading
        # a frozen gate (two clean-clone suites had such a cascade; its cause is not known yet:
        # diagnose() tells how old the user's last gate and head messages are).
        self._lock = threading.Lock()
        self.error: Optional[BaseException] = None
        self._spin = threading.Thread(target=self._run, daemon=True)
        self._running = True
        self._spin.start()

    def _run(self) -> None:
        while self._running:
            try:
                with self._lock:
                    self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # noqa: BLE001 - shutting down
                if self._running:
                    self.error = exc
                    raise

    def _alive(self) -> None:
        if self.error is not None or not self._spin.is_alive():
            raise AssertionError(f"the test user's ROS thread died: {self.error!r}")

    def _on_gate(self, msg) -> None:
        self.gate, self.gate_at = msg, time.monotonic()
        if not self.gates or self.gates[-1][1:] != (msg.state, msg.activation, msg.reason):
            self.gates.append((self.gate_at, msg.state, msg.activation, msg.reason))

    def gate_story(self, t0: float, b: float, before: float = 0.2) -> str:
        """The gate's changes from ``before`` s ahead of ``t0`` to ``b``, times relative to t0."""
        with self._lock:
            rows = [g for g in self.gates if t0 - before <= g[0] <= b]
        return '; '.join(f'{t - t0:+.3f} s state {s} activation {n} ({why})'
                         for t, s, n, why in rows)

    def _keeper(self, topic: str) -> Callable:
        def keep(msg) -> None:
            self.poses[topic].append((time.monotonic(), msg.beta_valid and msg.alpha_valid,
                                      math.degrees(msg.beta), math.degrees(msg.alpha)))
        return keep

    def recent_poses(self, seconds: float = 3.0) -> str:
        """Per pose topic over the last ``seconds``: messages, how many valid, last β/α (deg)."""
        with self._lock:                   # the ROS thread appends while it spins
            kept = {topic: list(rows) for topic, rows in self.poses.items()}
        now, out = time.monotonic(), []
        for topic, rows in kept.items():
            rows = [r for r in rows if now - r[0] <= seconds]
            last = (f', last β {rows[-1][2]:.1f} α {rows[-1][3]:.1f} '
                    f'{"valid" if rows[-1][1] else "invalid"}') if rows else ''
            out.append(f'{topic} {len(rows)} msgs, {sum(r[1] for r in rows)} valid{last}')
        return f'last {seconds:.0f} s: ' + '; '.join(out)

    def _on_head(self, msg) -> None:
        self.head_at = time.monotonic()
        if msg.beta_valid:
            self.head_valid_at = time.monotonic()

    def look(self, yaw: float, pitch: float = 0.0, face: bool = True, eyes: bool = True) -> float:
        """Set the rendered head at once; returns the monotonic time of the change."""
        tmp = self.pose_file.with_suffix('.tmp')
        tmp.write_text(f'{yaw} {pitch} {int(face)} {int(not eyes)}\n')
        t = time.monotonic()
        os.replace(tmp, self.pose_file)
        self._pose = (yaw, pitch)
        return t

    def turn_head(self, yaw: float, pitch: float = 0.0, seconds: float = 0.4) -> None:
        """Turn the head as a person does (a smooth 0.4 s ramp.

        A 15 deg jump within one frame is no head motion: the eye tracker rightly loses it).
        """
        y0, p0 = getattr(self, '_pose', (0.0, 0.0))
        steps = max(1, int(seconds * 30))
        for i in range(1, steps + 1):
            w = 0.5 - 0.5 * math.cos(math.pi * i / steps)
            self.look(y0 + w * (yaw - y0), p0 + w * (pitch - p0))
            time.sleep(seconds / steps)

    def call(self, name: str, data: Optional[bool] = None, timeout: float = 10.0):
        """Call a service.

        A request lost to a server that restarted is sent again on a new client (the first request
        can reach it before its reply path is matched).
        """
        for _ in range(3):
            client = self.clients[name]
            if not client.wait_for_service(timeout_sec=timeout):
                raise AssertionError(f'service {client.srv_name} not available')
            req = self._types[name].Request()
            if data is not None:
                req.data = data
            done = threading.Event()
            future = client.call_async(req)
            future.add_done_callback(lambda _: done.set())
            if done.wait(timeout):
                return future.result()
            self._alive()
            with self._lock:
                self.node.destroy_client(client)
                self.clients[name] = self.node.create_client(self._types[name], client.srv_name)
        raise AssertionError(f'{name} did not answer')

    def state(self) -> Optional[int]:
        self._alive()
        return self.gate.state if self.gate is not None else None

    def publisher(self, msg_type, topic: str, qos=None):
        from headchair_common.qos import command_qos
        with self._lock:
            return self.node.create_publisher(msg_type, topic, qos or command_qos())

    def destroy_publisher(self, pub) -> None:
        with self._lock:
            self.node.destroy_publisher(pub)

    def close(self) -> None:
        self._running = False
        self._spin.join(2.0)
        self.executor.shutdown(timeout_sec=1.0)    # before the node: conftest.Spinner.remove
        self.node.destroy_node()


def wait_for(pred: Callable[[], bool], timeout: float, what) -> None:
    """Poll ``pred``; on timeout fail with ``what`` (a string, or a callable asked then)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError(f'timed out after {timeout:.0f} s waiting for '
                         f'{what() if callable(what) else what}')


class Results:
    """Per case: seconds from fault to exact zero at the wheels, and whether it moved again."""

    def __init__(self) -> None:
        self.rows: Dict[str, Dict[str, object]] = {}

    def add(self, case: str, bound: float, zero_s: Optional[float], moved_again: bool,
            story: str = '') -> None:
        """One repeat; ``story`` (what it did: Rig._story) is kept when it moved again."""
        row = self.rows.setdefault(case, {'bound': bound, 'zero': [], 'moved': 0, 'n': 0,
                                          'stories': []})
        row['n'] += 1
        row['moved'] += int(moved_again)
        if moved_again and story:
            row['stories'].append(story)
        if zero_s is not None:
            row['zero'].append(zero_s)

    def table(self) -> str:
        out = ['| fault (3 repeats each) | bound (s) | zero at the wheels, median / max (s) | '
               'moved again before neutral / re-enable | holds |', '|---|---|---|---|---|']
        for case, r in self.rows.items():
            z = r['zero']
            if r['bound'] is None:
                zero = 'never moved'
                ok = not z and not r['moved']
            else:
                zero = (f'{statistics.median(z):.3f} / {max(z):.3f}' if len(z) == r['n']
                        else f'{r["n"] - len(z)} of {r["n"]} never zero')
                ok = len(z) == r['n'] and max(z) <= r['bound'] and not r['moved']
            out.append(f'| {case} | {r["bound"] if r["bound"] is not None else "-"} | {zero} | '
                       f'{r["moved"]} of {r["n"]} | {"yes" if ok else "NO"} |')
        return '\n'.join(out)
