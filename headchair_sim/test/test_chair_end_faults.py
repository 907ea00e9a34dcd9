"""Chair-end rules under injected faults, on a real driver_node process and a real pty.

chair_emulator and driver_node run as their own processes over a pseudo-terminal; the driver is
killed, frozen and restarted like a user or a crash would, the line cut with SIGUSR2, the port
unplugged by ending the emulator. The emulator's --trace file (CLOCK_MONOTONIC stamps, the clock
of this process's time.monotonic) gives every applied command, target change and handshake. The
controller and gate stand-ins (conftest) publish what dynamic_node and kinematic_node publish,
without re-arming: every "no motion before a fresh activation" below is checked, then the
stand-in activates the gate (as the real one does after WAIT_NEUTRAL) and the chair must move
again, ramped. Times are measured at the emulator: the change of its velocity target to an exact
zero that then holds. HEADCHAIR_FAULT_REPEATS repeats each case; bench/chair_end_faults.py runs
them several times and prints the table of docs/safety-chair.md.
"""
from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from headchair_msgs.msg import ChairState, ControlStatus
from std_msgs.msg import Bool

from headchair_common.qos import latched_qos

BIN = os.path.dirname(sys.executable) + '/'
REPEATS = int(os.environ.get('HEADCHAIR_FAULT_REPEATS', '1'))
DRIVE = (0.2, 0.3)          # m/s, rad/s: dynamic_node's limits
BUDGET = 0.5                # s: control or driver fault -> zero at the chair
NEUTRAL = 0.1               # s: emulator neutral after the last serial command
QUIET = 1.0                 # s watched for motion that must not happen
RESULTS: dict = {}


def _record(case: str, value: float) -> None:
    RESULTS.setdefault(case, []).append(value)


@pytest.fixture(scope='module', autouse=True)
def _table(request):
    yield
    if not RESULTS:
        return
    lines = ['', 'chair-end faults, zero at the emulator (s): case | n | median | max']
    for case, v in RESULTS.items():
        lines.append(f'{case} | {len(v)} | {statistics.median(v):.3f} | {max(v):.3f}')
    capture = request.config.pluginmanager.get_plugin('capturemanager')
    with capture.global_and_fixture_disabled():
        print('\n'.join(lines), flush=True)
    out = os.environ.get('HEADCHAIR_FAULT_TABLE')
    if out:
        with open(out, 'w') as f:
            json.dump(RESULTS, f, indent=1)


class Emulator:
    """A chair_emulator process and its trace."""

    def __init__(self, link: str, trace: str) -> None:
        self.trace = trace
        self.proc = subprocess.Popen([BIN + 'chair_emulator', '--link', link, '--trace', trace],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline().startswith('READY '), 'chair_emulator did not start'

    def events(self, kind: str) -> list:
        """(t, values) of every ``kind`` line written so far."""
        out = []
        with open(self.trace, encoding='ascii') as f:
            for line in f:
                fields = line.split()
                if len(fields) >= 2 and fields[1] == kind and line.endswith('\n'):
                    out.append((float(fields[0]), tuple(float(x) for x in fields[2:])))
        return out

    def target(self) -> tuple:
        targets = self.events('target')
        return targets[-1][1] if targets else (0.0, 0.0)

    def last_command_before(self, t: float) -> float:
        return max(c for c, _ in self.events('cmd') if c <= t)

    def handshake_after(self, t: float) -> float:
        return next((h for h, _ in self.events('handshake') if h > t), None)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        self.proc.communicate(timeout=5)


class Rig:
    """driver_node and chair_emulator processes plus the stand-ins, with the measurements."""

    def __init__(self, spinner, tmp_path, cmd_source, collector_factory) -> None:
        self.spinner, self.tmp = spinner, tmp_path
        self.link = str(tmp_path / 'chair')
        self.emulators = 0
        self.emulator = self.start_emulator()
        self.ctrl, self.gate = cmd_source, cmd_source.gate
        self.gate.rearm = False
        self.gate.set_state(ControlStatus.STATE_DISABLED)
        self.states = collector_factory()
        self.diags = collector_factory()
        cmd_source.create_subscription(ChairState, '/headchair/chair_state', self.states, 200)
        cmd_source.create_subscription(DiagnosticArray, '/diagnostics', self.diags, 50)
        self.driver = None
        self.start_driver()

    def start_emulator(self) -> Emulator:
        self.emulators += 1
        return Emulator(self.link, str(self.tmp / f'trace{self.emulators}.txt'))

    def start_driver(self) -> None:
        self.driver = subprocess.Popen([BIN + 'driver_node', '--ros-args', '-p',
                                        f'port:={self.link}'],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                       text=True)
        self.started_at = time.monotonic()

    def stop_driver(self) -> None:
        if self.driver.poll() is None:
            self.driver.kill()
        self.driver.communicate(timeout=5)

    def connected(self, after: float) -> bool:
        return any(t > after and m.link_state == ChairState.LINK_CONNECTED
                   for t, m in zip(self.states.times, self.states.msgs))

    def targets_since(self, t0: float) -> list:
        return [(t, v) for t, v in self.emulator.events('target') if t >= t0]

    def ready(self, timeout: float = 60.0) -> None:
        """Wait until nothing but the gate's activation keeps the guard from arming.

        Link up, controller and heartbeat reaching it, no foreign publisher (a fresh
        diagnostics status).
        """
        after = time.monotonic()

        def ok() -> bool:
            diags = [m for t, m in zip(self.diags.times, self.diags.msgs) if t > after]
            guard = [st for m in diags for st in m.status if st.name.endswith('command guard')]
            if not guard or not self.connected(after):
                return False
            reason = {kv.key: kv.value for kv in guard[-1].values}['reason']
            return (guard[-1].level != DiagnosticStatus.ERROR
                    and not reason.startswith('gate heartbeat')
                    and not self.states.last.fault_flags & ChairState.FAULT_CMD_TIMEOUT)
        if not self.spinner.spin_until(ok, timeout):
            guard = [(st.level, {kv.key: kv.value for kv in st.values}) for m in self.diags.msgs
                     for st in m.status if st.name.endswith('command guard')]
            last = self.states.last
            pytest.fail(f'the chair end never became ready: guard {guard[-1:]}, chair state '
                        f'{last and (last.link_state, last.fault_flags)}, '
                        f'{len(self.states)} states')

    def guard_reason(self) -> str:
        guard = [st for m in self.diags.msgs for st in m.status
                 if st.name.endswith('command guard')]
        return {kv.key: kv.value for kv in guard[-1].values}['reason'] if guard else '?'

    def activate(self) -> float:
        """Activate until the chair reaches DRIVE.

        Returns the time of the activation that did. A loaded machine can cause a genuine
        fault stop (a heartbeat or a command starved past its timeout) right after an
        activation; the real gate then activates again too.
        """
        for _ in range(5):
            t0 = time.monotonic()
            self.gate.activate()
            if self.spinner.spin_until(lambda: self.emulator.target() == DRIVE, 3.0):
                return t0
        pytest.fail(f'the chair did not move after a fresh activation: {self.guard_reason()}')

    def drive(self, timeout: float = 60.0) -> None:
        """Link up, a fresh activation, DRIVE reached at the chair."""
        self.ctrl.command = DRIVE
        self.ready(timeout)
        self.activate()

    def zero_after(self, t0: float, timeout: float = 3.0, hold: float = 0.5) -> float:
        """Seconds from ``t0`` to the exact zero target that then holds for ``hold`` s.

        A loaded machine can starve the driver past the chair's 80 ms watchdog for a moment.
        """
        def holding_zero():
            targets = self.targets_since(t0)
            if (not targets or targets[-1][1] != (0.0, 0.0)
                    or time.monotonic() - targets[-1][0] < hold):
                return None
            return targets[-1][0]
        assert self.spinner.spin_until(lambda: holding_zero() is not None, timeout), 'no zero'
        return holding_zero() - t0

    def quiet(self, seconds: float = QUIET) -> None:
        """Nothing moves for ``seconds`` although the controller keeps commanding DRIVE."""
        t0 = time.monotonic()
        self.spinner.spin_for(seconds)
        moved = [v for _, v in self.targets_since(t0) if v != (0.0, 0.0)]
        assert not moved and self.emulator.target() == (0.0, 0.0), \
            f'moved before a fresh activation: {moved[:3]}'

    def resumes_ramped(self) -> None:
        """A fresh activation moves the chair again, from zero, never in one step."""
        self.ready()
        t0 = self.activate()
        moving = [(t, v) for t, v in self.targets_since(t0) if v != (0.0, 0.0)]
        # 1.0 m/s^2: 0.02 m/s per 50 Hz command, 0.05 at most after a late tick; the emulator
        # may apply only the later of two commands it reads at once on a loaded machine.
        assert moving[0][1][0] <= 0.1, moving[:3]
        assert moving[-1][0] - moving[0][0] >= 0.1, moving    # 0 -> 0.2 m/s takes 0.2 s

    def close(self) -> None:
        self.stop_driver()
        self.emulator.close()


@pytest.fixture
def rig(spinner, tmp_path, cmd_source, collector_factory):
    r = Rig(spinner, tmp_path, cmd_source, collector_factory)
    try:
        yield r
    finally:
        r.close()


def _foreign_counts(diags) -> dict:
    out = {}
    for msg in diags.msgs:
        for st in msg.status:
            out.update({kv.key: int(kv.value) for kv in st.values
                        if kv.key.startswith('foreign /')})
    return out


def test_foreign_cmd_vel_never_moves_the_chair_disabled_or_enabled(rig, spinner):
    """A teleop node publishing 0.5 m/s on /cmd_vel.

    With the gate disabled nothing moves; with the chair driving under an activation it stops
    (and is reported), never accelerates.
    """
    rig.ctrl.command = DRIVE
    rig.ready()
    for _ in range(REPEATS):
        foreign = spinner.add(type(rig.ctrl)(name='teleop', context=spinner.context))
        foreign.command = (0.5, 0.0)
        rig.quiet(2.0)                                    # gate DISABLED, two publishers
        spinner.remove(foreign)
        rig.resumes_ramped()
        t0 = time.monotonic()
        foreign = spinner.add(type(rig.ctrl)(name='teleop', context=spinner.context))
        foreign.command = (0.5, 0.0)
        zero = rig.zero_after(t0)
        _record('foreign /cmd_vel publisher appears (enabled)', zero)
        assert zero <= BUDGET, zero
        assert max(v[0] for _, v in rig.targets_since(t0)) <= DRIVE[0]
        rig.quiet()
        spinner.remove(foreign)
        rig.gate.set_state(ControlStatus.STATE_DISABLED)
    assert spinner.spin_until(lambda: _foreign_counts(rig.diags).get('foreign /teleop', 0) > 0,
                              3.0), 'foreign publisher not reported on /diagnostics'


def test_stale_gate_heartbeat_zeroes_and_its_return_does_not_resume(rig, spinner):
    """The gate stops beating (kinematic_node frozen).

    Zero within the budget; the same activation beating again (SIGCONT) moves nothing; a fresh
    activation does.
    """
    rig.drive()
    for _ in range(REPEATS):
        rig.gate.beating = False
        t0 = rig.gate.last_beat
        zero = rig.zero_after(t0)
        _record('gate heartbeat stops (last heartbeat -> zero)', zero)
        assert 0.2 <= zero <= BUDGET, zero
        spinner.spin_for(1.5)
        rig.gate.beating = True
        rig.quiet()
        rig.resumes_ramped()


def test_estop_latched_zeroes_and_release_needs_a_fresh_activation(rig, spinner):
    pub = rig.ctrl.create_publisher(Bool, '/headchair/estop', latched_qos())
    rig.drive()
    for _ in range(REPEATS):
        t0 = time.monotonic()
        pub.publish(Bool(data=True))
        zero = rig.zero_after(t0)
        _record('E-stop engaged (/headchair/estop true)', zero)
        assert zero <= BUDGET, zero
        rig.quiet()
        pub.publish(Bool(data=False))
        rig.quiet()
        rig.resumes_ramped()


def test_driver_killed_then_restarted_never_steps_or_resumes_alone(rig, spinner):
    """driver_node SIGKILL, then restarted: no step, no motion before a fresh activation.

    The chair's own watchdog zeroes it <= 0.1 s after the last frame; a restarted driver under
    the same, still ACTIVE activation never moves it, and after a fresh one the chair ramps from
    zero.
    """
    rig.drive()
    for _ in range(REPEATS):
        t0 = time.monotonic()
        rig.driver.kill()
        zero = rig.zero_after(t0)
        neutral = t0 + zero - rig.emulator.last_command_before(t0 + zero)
        _record('driver_node SIGKILL (kill -> zero)', zero)
        _record('emulator neutral after the last serial command', neutral)
        assert neutral <= NEUTRAL and zero <= BUDGET, (neutral, zero)
        rig.stop_driver()
        rig.start_driver()
        rig.ready()
        rig.quiet()
        rig.resumes_ramped()


def test_driver_frozen_2s_re_handshakes_and_waits_for_a_fresh_activation(rig, spinner):
    """driver_node SIGSTOP 2 s, then SIGCONT: a fresh handshake, CONNECTED only when true.

    Zero <= 0.1 s after the last frame, the chair drops the handshake; after SIGCONT the driver
    handshakes again, reports CONNECTED only once the chair has accepted it, and nothing moves
    before a fresh activation.
    """
    rig.drive()
    for _ in range(REPEATS):
        t0 = time.monotonic()
        rig.driver.send_signal(signal.SIGSTOP)
        zero = rig.zero_after(t0)
        neutral = t0 + zero - rig.emulator.last_command_before(t0 + zero)
        _record('driver_node SIGSTOP (last frame -> zero)', neutral)
        assert neutral <= NEUTRAL, neutral
        spinner.spin_for(2.0)
        t1 = time.monotonic()
        rig.driver.send_signal(signal.SIGCONT)
        em = rig.emulator
        assert spinner.spin_until(
            lambda: em.handshake_after(t1) is not None and rig.connected(t1), 3.0), \
            'no fresh handshake after SIGCONT'
        handshake = em.handshake_after(t1)
        _record('driver_node SIGCONT -> fresh handshake', handshake - t1)
        # By the driver's own stamps (ROS clock = this machine's wall clock): delivery to this
        # process may lag on a loaded machine, the moment the driver claimed CONNECTED does not.
        wall = time.time() - time.monotonic()
        early = [s for s in (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - wall
                             for m in rig.states.msgs if m.link_state == ChairState.LINK_CONNECTED)
                 if t1 < s < handshake]
        assert not early, 'CONNECTED reported before the chair accepted the new handshake'
        rig.quiet()
        rig.resumes_ramped()


def test_serial_line_cut_2s_needs_a_fresh_activation(rig, spinner):
    """Every byte lost for 2 s.

    The chair is neutral <= 0.1 s after the last frame it got; when bytes flow again the driver
    re-handshakes and the chair stays still until a fresh activation.
    """
    rig.drive()
    for _ in range(REPEATS):
        t0 = time.monotonic()
        rig.emulator.proc.send_signal(signal.SIGUSR2)
        zero = rig.zero_after(t0)
        neutral = t0 + zero - rig.emulator.last_command_before(t0 + zero)
        _record('serial line cut 2 s (last frame through -> zero)', neutral)
        assert neutral <= NEUTRAL, neutral
        assert spinner.spin_until(lambda: rig.emulator.handshake_after(t0 + 2.0), 4.0)
        rig.quiet()
        rig.resumes_ramped()


def test_serial_link_closed_and_reopened_needs_a_fresh_activation(rig, spinner):
    """The port disappears and comes back: no motion before a fresh activation.

    Unplugged: the emulator process ends, a chair comes back on the same path; the driver reports
    LINK_DISCONNECTED, handshakes anew, and nothing moves before a fresh activation.
    """
    rig.drive()
    for _ in range(REPEATS):
        t0 = time.monotonic()
        rig.emulator.close()
        assert spinner.spin_until(lambda: any(
            t > t0 and m.link_state == ChairState.LINK_DISCONNECTED
            for t, m in zip(rig.states.times, rig.states.msgs)), 3.0)
        rig.emulator = rig.start_emulator()
        assert spinner.spin_until(lambda: rig.emulator.handshake_after(t0) is not None, 5.0)
        rig.ready()
        rig.quiet()
        rig.resumes_ramped()
