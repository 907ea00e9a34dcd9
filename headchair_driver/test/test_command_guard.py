"""Chair-end rules: fresh armed activation, E-stop, stale inputs, ramps, foreign publishers."""
import math

import pytest

from headchair_driver.core import CommandGuard, GuardConfig
from headchair_driver.core.command_guard import (FAULT_CMD_TIMEOUT, FAULT_NOT_ARMED, GATE_ACTIVE,
                                                 GATE_STOPPING)

DT = 0.02  # the driver's 50 Hz command period
GATE_DISABLED, GATE_WAIT_NEUTRAL = 1, 2


class Bench:
    """A guard fed at 50 Hz by a 20 Hz gate heartbeat and a 50 Hz controller."""

    def __init__(self, start: float = 100.0) -> None:
        self.t = start
        self.guard = CommandGuard(GuardConfig(), start)
        self.state, self.since, self.activation = GATE_DISABLED, 0.0, 0
        self.cmd = (0.0, 0.0)
        self.heartbeat = True
        self.link = True

    def activate(self) -> None:
        self.state, self.since, self.activation = GATE_ACTIVE, self.t, self.activation + 1

    def run(self, seconds: float) -> list:
        """Outputs (u, omega) of every step over ``seconds``."""
        out = []
        for _ in range(round(seconds / DT)):
            self.t += DT
            if self.heartbeat and round(self.t / DT) % 2 == 0:
                since = self.since if self.state == GATE_ACTIVE else 0.0
                self.guard.gate(self.state, self.t, since, self.activation, self.t)
            if self.cmd is not None:
                self.guard.command(*self.cmd, self.t)
            o = self.guard.step(self.t, self.link)
            out.append((o.u, o.omega))
        return out


def _armed_bench(cmd=(0.2, 0.5)) -> Bench:
    b = Bench()
    b.run(0.1)
    b.activate()
    b.cmd = cmd
    b.run(1.0)
    assert b.guard.last.armed and (b.guard.last.u, b.guard.last.omega) == cmd
    return b


def test_no_gate_or_gate_not_active_holds_zero():
    b = Bench()
    b.cmd = (0.2, 0.3)
    b.heartbeat = False
    assert set(b.run(0.5)) == {(0.0, 0.0)}
    assert b.guard.last.faults & FAULT_NOT_ARMED and 'never received' in b.guard.last.reason
    b.heartbeat = True
    for state in (GATE_DISABLED, GATE_WAIT_NEUTRAL, GATE_STOPPING, 5):
        b.state = state
        assert set(b.run(0.3)) == {(0.0, 0.0)}, state
        assert not b.guard.last.armed


def test_activation_ramps_from_zero_at_the_configured_acceleration():
    """ACTIVE after start-up: motion, and |u|, |omega| grow by <= 1.0 m/s^2, 3.0 rad/s^2."""
    b = Bench()
    b.run(0.1)
    b.activate()
    b.cmd = (0.2, -0.6)
    out = b.run(0.5)
    u = [o[0] for o in out]
    w = [o[1] for o in out]
    assert u[0] == pytest.approx(0.02) and w[0] == pytest.approx(-0.06)
    assert max(abs(a - c) for a, c in zip([0.0] + u, u)) <= 1.0 * DT + 1e-12
    assert max(abs(a - c) for a, c in zip([0.0] + w, w)) <= 3.0 * DT + 1e-12
    assert out[-1] == (0.2, -0.6)
    assert b.guard.last.faults == 0


def test_stop_and_reversal_are_never_delayed():
    """Towards zero at once; a sign change goes through zero and then ramps."""
    b = _armed_bench((0.2, 0.5))
    b.cmd = (0.0, -0.5)
    first = b.run(DT)[0]
    assert first == (0.0, pytest.approx(-3.0 * DT))


def test_restarted_chair_end_never_moves_under_an_old_activation():
    """The gate has been ACTIVE since before this process started.

    Zero, FAULT_NOT_ARMED, until the gate leaves ACTIVE and enters it again.
    """
    b = Bench()
    b.state, b.since, b.activation = GATE_ACTIVE, b.t - 5.0, 7
    b.cmd = (0.2, 0.0)
    assert set(b.run(1.0)) == {(0.0, 0.0)}
    assert b.guard.last.faults & FAULT_NOT_ARMED and 'activation 7' in b.guard.last.reason
    b.state = GATE_WAIT_NEUTRAL
    b.run(0.1)
    b.activate()
    assert b.run(0.1)[-1][0] > 0.0


def test_stale_heartbeat_stops_and_resuming_needs_a_fresh_activation():
    """No heartbeat for 0.25 s stops the chair; the same activation beating again does not.

    Zero within one step after the timeout; heartbeats of the same activation coming back (a
    frozen gate resumed) do not move the chair.
    """
    b = _armed_bench()
    b.heartbeat = False
    out = b.run(0.4)
    first_zero = next(i for i, o in enumerate(out) if o == (0.0, 0.0))
    assert 0.20 <= (first_zero + 1) * DT <= 0.25 + 2 * DT  # last heartbeat was <= 1 step ago
    b.heartbeat = True
    assert set(b.run(1.0)) == {(0.0, 0.0)}
    assert 'fault stop (gate heartbeat stale' in b.guard.last.reason
    b.state = GATE_WAIT_NEUTRAL
    b.run(0.1)
    b.activate()
    assert b.run(0.1)[-1] != (0.0, 0.0)


def test_old_stamped_heartbeat_is_stale_even_if_it_just_arrived():
    """A backlog released after a freeze: fresh arrival, old stamp -> refused."""
    b = _armed_bench()
    g = b.guard
    b.heartbeat = False
    b.t += DT
    g.gate(GATE_ACTIVE, b.t - 0.3, b.since, b.activation, b.t)
    assert g.step(b.t).u == 0.0 and 'stamp 0.30 s old' in g.last.reason
    g.gate(GATE_ACTIVE, b.t + 0.3, b.since, b.activation, b.t)  # from the future: refused too
    assert g.step(b.t).u == 0.0


def test_stopping_lets_only_decreasing_commands_through():
    b = _armed_bench((0.2, 0.5))
    b.state = GATE_STOPPING
    b.cmd = (0.1, 0.6)
    assert b.run(DT)[-1] == (0.1, 0.5)  # |omega| may not grow
    b.cmd = (0.15, 0.2)
    assert b.run(DT)[-1] == (0.1, 0.2)
    b.state = GATE_DISABLED
    assert b.run(DT)[-1] == (0.0, 0.0)


def test_estop_zeroes_and_release_needs_a_fresh_activation():
    b = _armed_bench()
    b.guard.estop(True, b.t)
    assert b.run(DT)[-1] == (0.0, 0.0)
    b.run(0.5)
    b.guard.estop(False, b.t)
    assert set(b.run(0.5)) == {(0.0, 0.0)} and 'E-stop' in b.guard.last.reason
    b.state = GATE_DISABLED
    b.run(0.1)
    b.activate()
    assert b.run(0.1)[-1] != (0.0, 0.0)


def test_command_timeout_is_a_fault_stop():
    """The controller silent for 0.2 s is a fault stop.

    Zero, FAULT_CMD_TIMEOUT; its return (a frozen dynamic_node resumed) does not move the chair
    under the same activation.
    """
    b = _armed_bench()
    b.cmd = None
    out = b.run(0.4)
    first_zero = next(i for i, o in enumerate(out) if o == (0.0, 0.0))
    assert (first_zero + 1) * DT == pytest.approx(0.2 + DT)
    assert b.guard.last.faults & FAULT_CMD_TIMEOUT
    b.cmd = (0.2, 0.5)
    assert set(b.run(1.0)) == {(0.0, 0.0)}


def test_link_loss_restarts_the_ramp_from_zero_and_needs_a_fresh_activation():
    b = _armed_bench((0.2, 0.0))
    b.link = False
    assert set(b.run(0.5)) == {(0.0, 0.0)}
    b.link = True
    assert set(b.run(0.5)) == {(0.0, 0.0)}
    assert 'link to the chair' in b.guard.last.reason
    b.state = GATE_DISABLED
    b.run(0.1)
    b.activate()
    moving = [u for u, _ in b.run(0.1) if u != 0.0]
    assert moving[0] == pytest.approx(1.0 * DT)  # from zero, not a step to 0.2


def test_a_command_sent_while_the_link_was_down_is_never_applied_after_it():
    """An outage-era command is not applied under the activation that follows the reconnection.

    The controller's last command came during the outage and is still younger than cmd_timeout
    when the link and then a new activation are back: the chair holds zero until a newer one.
    """
    b = _armed_bench((0.2, 0.0))
    b.link = False
    b.cmd = (0.6, 0.2)
    b.run(0.1)
    b.cmd = None                      # the controller stops; its last command is 20 ms old
    b.link = True
    b.run(0.04)                       # link up
    b.activate()                      # and the gate re-activates right after it
    assert set(b.run(0.1)) == {(0.0, 0.0)}
    assert 'newer than the last stop' in b.guard.last.reason
    b.cmd = (0.2, 0.0)                # fresh
    moving = [u for u, _ in b.run(0.1) if u != 0.0]
    assert moving and moving[0] == pytest.approx(1.0 * DT)


def test_foreign_command_is_counted_and_stops_the_chair():
    b = _armed_bench()
    assert b.guard.reject_foreign('/teleop', b.t) == 1
    assert b.guard.reject_foreign('/teleop', b.t) == 2
    assert b.run(DT)[-1] == (0.0, 0.0) and b.guard.foreign == {'/teleop': 2}
    assert set(b.run(0.5)) == {(0.0, 0.0)}


def test_non_finite_command_is_a_zero_command():
    b = _armed_bench()
    assert not b.guard.command(math.nan, 0.0, b.t)
    out = b.guard.step(b.t + DT)
    assert (out.u, out.omega) == (0.0, 0.0) and out.armed


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match='gate_timeout'):
        GuardConfig(gate_timeout=0.0)
