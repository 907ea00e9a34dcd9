"""The demo run shared by the end-to-end tests: one `./run.sh` per test session (it takes ~30 s)."""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import pytest

ROOT = Path(__file__).resolve().parents[1]
GRAPH_EXECUTABLES = ('camera_node', 'vision_node', 'fusion_node', 'kinematic_node',
                     'dynamic_node', 'driver_node', 'chair_emulator')


@dataclass
class DemoRun:
    """Where one `./run.sh` run left its bag, report and logs, and how it ended."""

    out: Path
    returncode: int
    output: str
    wall_s: float

    @property
    def bag(self) -> Path:
        return self.out / 'bag'

    @property
    def report(self) -> Path:
        return self.out / 'report'


def missing_executables() -> list:
    """Graph executables not installed yet (the end-to-end tests need all of them)."""
    return [e for e in GRAPH_EXECUTABLES if not (ROOT / '.venv' / 'bin' / e).exists()]


def _run_sh(out: Path, *args: str, timeout: float = 150.0) -> DemoRun:
    """Run ./run.sh with ``args`` into ``out`` on this test run's ROS domain."""
    start = time.monotonic()
    proc = subprocess.run([str(ROOT / 'run.sh'), '--out', str(out), *args],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout, env=dict(os.environ))
    return DemoRun(out, proc.returncode, proc.stdout, time.monotonic() - start)


def _starved(out: Path) -> str:
    """How many head poses kinematic_node refused as late in a run ('' if none).

    Not the control-loop stall at start-up: every node imports at once there, before any motion.
    """
    log = out / 'logs' / 'kinematic_node.log'
    late = log.read_text(errors='replace').count('refused a head pose') if log.exists() else 0
    return f'{late} late head poses refused' if late else ''


def run_fed(new_out: Callable[[], Path], *args: str, attempts: int = 3) -> DemoRun:
    """``./run.sh args`` until a run is not starved (at most ``attempts``); the last run.

    The drive tests need a machine that keeps up with 30 fps: a starved one (a burst on this
    shared 2-core machine: clean-clone runs saw the camera at 7-20 fps for seconds) rightly stops
    the chair for late poses and the scripted turns are not driven. Each attempt runs in a fresh
    folder from ``new_out``; earlier runs' folders are kept for their logs.
    """
    for attempt in range(1, attempts):
        out = new_out()
        run = _run_sh(out, *args)
        starved = _starved(out)
        if run.returncode != 0 or not starved:
            return run
        print(f'\nrun {attempt} of {" ".join(args)} starved ({starved}): running it again',
              flush=True)
    return _run_sh(new_out(), *args)


@pytest.fixture(scope='session')
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DemoRun]:
    """`./run.sh --duration 40` on the built-in rendered drive (ends with the input, ~20 s)."""
    missing = missing_executables()
    if missing:
        pytest.fail(f'graph executables not installed: {", ".join(missing)} (run scripts/setup.sh)')
    run = run_fed(lambda: tmp_path_factory.mktemp('demo') / 'run', '--duration', '40')
    out = run.out
    if run.returncode != 0:
        logs = '\n'.join(f'--- {p.name}\n{p.read_text()[-1500:]}'
                         for p in sorted((out / 'logs').glob('*.log')))
        pytest.fail(f'./run.sh failed ({run.returncode}):\n{run.output}\n{logs}')
    yield run
    shutil.rmtree(out, ignore_errors=True)


@pytest.fixture(scope='session')
def run_sh_fed() -> Callable[..., DemoRun]:
    """Run ./run.sh again while starved (run_fed): new out folder from a callable, options."""
    return run_fed


@pytest.fixture(scope='session')
def run_sh() -> Callable[..., DemoRun]:
    """Run ./run.sh (out folder, then its options) on this test run's domain."""
    return _run_sh
