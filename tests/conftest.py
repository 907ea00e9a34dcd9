"""The demo run shared by the end-to-end tests: one `./run.sh` per test session (it takes ~30 s)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from drive_script import FPS, driving_window, script_time  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
_LOG_TIME = re.compile(r'\[\w+\] \[(\d+\.\d+)\]')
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

    def require_ok(self) -> None:
        """Fail the test with run.sh's output and each log's tail unless the run exited 0."""
        if self.returncode != 0:
            logs = '\n'.join(f'--- {p.name}\n{p.read_text()[-1500:]}'
                             for p in sorted((self.out / 'logs').glob('*.log')))
            pytest.fail(f'./run.sh failed ({self.returncode}):\n{self.output}\n{logs}')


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


_LATE = {'fusion_node': re.compile(r'refused a (homography|flow) pose|no fresh head pose input'),
         'kinematic_node': re.compile(r'refused a head pose|head pose late')}


def _enable_lag(exp) -> float:
    """s from the gate's first ACTIVE to dynamic_node's (one 50 Hz step when the graph keeps up)."""
    gate, control = exp.get('/headchair/gate_status'), exp.get('/headchair/control_status')
    g, c = gate['stamp'][gate['state'] == 3], control['stamp'][control['state'] == 3]
    return float(c[0] - g[0]) if g.size and c.size else 0.0


def _camera_pace(frames: np.ndarray, start: float, end: float) -> float:
    """Script seconds the camera delivered per second of its stamps over [start, end] s.

    1.0 when it kept its rate; NaN when the recording holds too few frames there.
    """
    t = script_time(frames, frames)
    inside = (t >= start) & (t <= end)
    if inside.sum() < 10:
        return float('nan')
    span = frames[inside][-1] - frames[inside][0]
    return float((t[inside][-1] - t[inside][0]) / span) if span > 0 else float('nan')


def _starved(out: Path) -> str:
    """Why a run of the rendered drive could not keep up with 30 fps ('' if it could).

    Late poses refused by fusion_node or kinematic_node while the script drives: either fades
    the gate and the scripted turn that follows is not driven (a local run: fusion_node got a
    homography pose 0.38 s late at the start of the left turn, both vision outputs having reached
    the recorder within 0.05 s). Only refusals from 0.5 s before the driving window to its end
    count, placed on the script by the recorded frames: one in the still neutral before the drive
    (replays had one at 1.05 s) changes nothing the tests look at. Poses that came late without
    being refused count too: fusion_node's 'no fresh head pose input' and the gate's 'head pose
    late' fade while the face is in view (two clean-clone suites: a replay faded from 1.7 s on,
    lost the pose at 4.6 s and waited for a neutral head through the whole drive, with no
    refusal logged, so it was not run again). Warnings are throttled (2 s),
    so the counts are lower bounds. And dynamic_node following the gate more than 0.15 s late at
    the enable (a local run: 0.31 s, and the auto-enable took 1.81 s instead of about 1.0). And
    camera_node rendering the first 2 s of the script (the neutral the auto-enable waits on)
    more than 10 % slower than real time: its frames come too late for any enable bound (a
    clean-clone suite: auto-enable 1.91 s after the first neutral frame, while the gate's status
    arrived as the camera was stamping the frame of script time 1.46 s).
    """
    from headchair_sim.experiments.series import load_experiment

    if not (out / 'bag').exists():
        return ''
    exp = load_experiment(out / 'bag')
    frames = exp.get('/camera/image_raw')['stamp']
    if frames.size < 2:
        return ''
    start, end = driving_window()
    found = []
    for node, what in _LATE.items():
        log = out / 'logs' / f'{node}.log'
        lines = log.read_text(errors='replace').splitlines() if log.exists() else []
        times = [float(m.group(1)) for m in (_LOG_TIME.match(x) for x in lines if what.search(x))
                 if m]
        late = sum(start - 0.5 <= t <= end for t in script_time(frames, np.array(times)))
        if late:
            found.append(f'{node}: {late} late-pose warnings')
    lag = _enable_lag(exp)
    if lag > 0.15:
        found.append(f'dynamic_node ACTIVE {lag:.2f} s after the gate')
    pace = _camera_pace(frames, 0.0, 2.0)
    if pace < 0.9:
        found.append(f'camera_node at {pace * FPS:.0f} fps over the first 2 s')
    return '; '.join(found)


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
    """`./run.sh` on the built-in rendered drive: it ends with the input (~20 s of frames).

    ``--duration 60`` is only a guard against a graph that never ends; it counts from the
    launch, start-up included (up to ~15 s on a loaded 2-core machine), so it must not be near
    the input's own length.
    """
    missing = missing_executables()
    if missing:
        pytest.fail(f'graph executables not installed: {", ".join(missing)} (run scripts/setup.sh)')
    run = run_fed(lambda: tmp_path_factory.mktemp('demo') / 'run', '--duration', '60')
    run.require_ok()
    yield run
    # the bag is most of the disk (~140 MB of frames); the logs stay to read a failed drive by
    shutil.rmtree(run.out / 'bag', ignore_errors=True)


@pytest.fixture(scope='session')
def run_sh_fed() -> Callable[..., DemoRun]:
    """Run ./run.sh again while starved (run_fed): new out folder from a callable, options."""
    return run_fed


@pytest.fixture(scope='session')
def run_sh() -> Callable[..., DemoRun]:
    """Run ./run.sh (out folder, then its options) on this test run's domain."""
    return _run_sh
