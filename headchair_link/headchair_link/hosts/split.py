"""The graph across two emulated computers (or on one), driven by the rendered sequence.

``SplitRun(net, split='angles')``: the chair computer runs ``graph.sh --part chair`` (fusion,
control, driver, chair emulator over a pty, link_node) plus a probe and the demo's auto-enable;
the camera computer runs ``graph.sh --part vision`` (vision_node, link_node), then, once the link
is up, camera_node in a second graph.sh. ``split=None`` runs the whole graph on one host instead.
Both computers hold one pairing key made by ``headchair_pair`` (mode 600).
"""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional

from .netns import Host, Network

ROOT = pathlib.Path(__file__).resolve().parents[3]
VENV = pathlib.Path(os.environ.get('HEADCHAIR_VENV', ROOT / '.venv'))
GRAPH = ROOT / 'scripts' / 'graph.sh'
DEMO = ROOT / 'headchair_sim' / 'config' / 'demo.yaml'


def read_probe(path: pathlib.Path) -> Dict[str, List[list]]:
    """probe.jsonl -> {topic: [[recv, stamp, a, b], ...]}."""
    out: Dict[str, List[list]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                topic, *rest = json.loads(line)
            except ValueError:
                continue            # a line cut by the stop
            out.setdefault(topic, []).append(rest)
    return out


class SplitRun:
    """Start, watch and stop one run; ``work`` holds logs, the key and the probe's output."""

    def __init__(self, net: Network, work: pathlib.Path, split: Optional[str] = 'angles',
                 vision: str = 'vision', chair: str = 'chair', sequence: str = 'driving',
                 loop: bool = False, source: str = 'render', jpeg_quality: int = 80) -> None:
        self.net, self.work, self.split = net, work, split
        self.vision: Host = net[vision]
        self.chair: Host = net[chair if split else vision]
        self.camera_args = (f'camera_node=-p source:={source} -p sequence:={sequence} '
                            f'-p loop:={str(loop).lower()} -p exit_at_end:={str(not loop).lower()}'
                            ' -p wait_for_subscribers:=1')
        self.jpeg = jpeg_quality
        self.procs: List[subprocess.Popen] = []
        self.key = work / 'keys' / 'link.key'
        self.probe_dir = work / 'probe'
        self.env = dict(os.environ, PYTHONUNBUFFERED='1')
        self.env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
        self.camera_started: Optional[float] = None

    def _graph(self, host: Host, name: str, args: List[str]) -> subprocess.Popen:
        logs = self.work / 'logs' / name
        logs.mkdir(parents=True, exist_ok=True)
        argv = ['bash', str(GRAPH), '--log-dir', str(logs), '--params', str(DEMO), *args]
        if self.split:
            argv += ['--split', self.split, '--key-file', str(self.key),
                     '--jpeg-quality', str(self.jpeg)]
        with open(logs / 'graph.log', 'ab') as err:
            proc = host.popen(argv, env=self.env, stdout=err, stderr=err)
        self.procs.append(proc)
        return proc

    def start(self, timeout: float = 60.0) -> None:
        """Chair side, vision side, wait for the link (or the graph), then the camera."""
        self.work.mkdir(parents=True, exist_ok=True)
        if self.split:
            subprocess.run([str(VENV / 'bin' / 'headchair_pair'), 'new', '--key-file',
                            str(self.key)], check=True, capture_output=True)
        py = VENV / 'bin' / 'python'
        extras = ['--extra', f'exec {py} -m headchair_link.hosts.probe {self.probe_dir}',
                  '--extra', f'exec {VENV / "bin" / "headchair_status"} --auto-enable']
        part = ['--part', 'chair'] if self.split else []
        main_nodes = 'vision_node,fusion_node,kinematic_node,dynamic_node,chair_emulator,' \
                     'driver_node,link_node'
        self._graph(self.chair, 'chair', part + ['--chair', 'emulator', '--only', main_nodes,
                                                 *extras])
        if self.split:
            self._graph(self.vision, 'vision',
                        ['--part', 'vision', '--only', 'vision_node,link_node'])
        self.wait(self._ready, timeout, 'the graph did not come up')
        self._graph(self.vision, 'camera', (['--part', 'vision'] if self.split else []) +
                    ['--chair', 'none', '--only', 'camera_node', '--node-args', self.camera_args])
        self.camera_started = time.time()

    def _ready(self) -> bool:
        probe = self.probe()
        if self.split:
            return any(level == 0 for _, _, level, _ in probe.get('link', []))
        return bool(probe.get('status'))

    def probe(self) -> Dict[str, List[list]]:
        """What the chair computer's probe has seen so far."""
        return read_probe(self.probe_dir / 'probe.jsonl')

    def wait(self, predicate, timeout: float, what: str) -> None:
        """Poll ``predicate`` until true; RuntimeError naming ``what`` and the logs if not."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            dead = [p for p in self.procs if p.poll() is not None and p.returncode != 0]
            if dead:
                break
            time.sleep(0.1)
        raise RuntimeError(f'{what}\n{self.logs()}')

    def press_enable(self) -> None:
        """The user presses enable on the chair computer."""
        (self.probe_dir / 'enable').touch()

    def logs(self, tail: int = 1200) -> str:
        """The tail of every log of the run, for a failure message."""
        return '\n'.join(f'--- {p.relative_to(self.work)}\n{p.read_text(errors="replace")[-tail:]}'
                         for p in sorted((self.work / 'logs').rglob('*.log')))

    def stop(self) -> None:
        """SIGTERM every graph (it stops its children), SIGKILL what is left."""
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        deadline = time.monotonic() + 20
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()

    def __enter__(self) -> 'SplitRun':
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


if __name__ == '__main__':      # quick manual run: python -m headchair_link.hosts.split WORK
    with Network(['vision', 'chair']) as n, SplitRun(n, pathlib.Path(sys.argv[1])) as r:
        time.sleep(45)
        print({k: len(v) for k, v in r.probe().items()})
