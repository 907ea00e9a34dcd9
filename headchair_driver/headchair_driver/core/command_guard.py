"""Last-stage command guard: the chair moves only under a fresh gate activation it has seen begin.

Every chair end (driver_node in front of the serial link, sim_node in place of a chair) passes
each velocity it applies through this one rule set, so nothing upstream - a foreign /cmd_vel
publisher, a controller that resumes from a freeze, a restarted node - can move the chair while
the safety gate (kinematic_node) is not ACTIVE. The chair end sends a non-zero velocity only if:

1. the latest gate heartbeat is fresh by its stamp and by its arrival, and its state is ACTIVE
   (STOPPING: only commands that do not increase |u| or |omega|);
2. the latched E-stop is released;
3. the gate entered ACTIVE (``active_since``) after ``armed_after``: the later of the moment this
   chair end's link last became healthy and its last fault stop (link loss, stale command, stale
   heartbeat, E-stop, foreign publisher). A restarted chair end, a reconnected link or a fault stop
   therefore never resumes under an old activation: the gate must leave ACTIVE and come back,
   which it does only with the user's head at neutral;
4. the command comes from the expected controller (the caller attributes it);
5. the command is fresh, was received after that same moment (a command sent while the link
   was down is never applied after it), and its growth is limited from the value this guard
   last let through
   (which starts at zero in every new process and after every link loss).

Pure and clock-free: the caller supplies every time as seconds on one clock, the ROS clock the
gate stamps with, so stamps and ``active_since`` compare directly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

# headchair_msgs/ControlStatus.STATE_* and ChairState.FAULT_* (numeric: no ROS import here).
GATE_ACTIVE, GATE_STOPPING = 3, 4
GATE_STATE_NAMES = ('UNCALIBRATED', 'DISABLED', 'WAIT_NEUTRAL', 'ACTIVE', 'STOPPING', 'ESTOP')
FAULT_CMD_TIMEOUT, FAULT_NOT_ARMED = 1, 64

#: Longest interval (s) one step may count for the ramp: a late step never buys a big jump.
MAX_RAMP_DT = 0.05


@dataclass(frozen=True)
class GuardConfig:
    """Limits of the chair end.

    Attributes:
        gate_timeout: a gate heartbeat older than this (s), by stamp or by arrival, is stale.
        cmd_timeout: a command older than this (s) is replaced by zero and counts as a fault stop.
        max_linear_acceleration: growth of |u| per second (m/s^2); decreases are never limited.
        max_angular_acceleration: growth of |omega| per second (rad/s^2).
    """

    gate_timeout: float = 0.25
    cmd_timeout: float = 0.2
    max_linear_acceleration: float = 1.0
    max_angular_acceleration: float = 3.0

    def __post_init__(self) -> None:
        for name in ('gate_timeout', 'cmd_timeout', 'max_linear_acceleration',
                     'max_angular_acceleration'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')


@dataclass(frozen=True)
class GuardOutput:
    """What the chair end applies now and why.

    Attributes:
        u (m/s), omega (rad/s): the velocity to send (exact zeros when not armed).
        armed: True while a fresh activation authorises motion.
        faults: ChairState FAULT_NOT_ARMED / FAULT_CMD_TIMEOUT bits.
        reason: why the chair end holds zero ('' while armed).
    """

    u: float
    omega: float
    armed: bool
    faults: int
    reason: str


def _ramp(last: float, target: float, step: float, may_grow: bool) -> float:
    """Target limited so that |value| grows by at most ``step`` from ``last``.

    Without ``may_grow`` it may not grow at all (nor cross zero); moving towards zero is always
    allowed at once.
    """
    lo, hi = min(0.0, last), max(0.0, last)
    if may_grow:
        lo, hi = lo - step, hi + step
    return min(max(target, lo), hi)


@dataclass
class _Gate:
    state: int
    stamp: float
    received: float
    active_since: float
    activation: int


class CommandGuard:
    """The chair-end rules above. Not thread-safe: the caller serializes access."""

    def __init__(self, config: GuardConfig, now: float) -> None:
        self.config = config
        self.armed_after = now  # nothing that happened before this process is trusted
        self.fault_reason = 'chair end started'
        self._gate: Optional[_Gate] = None
        self._estop = False
        self._cmd: Tuple[float, float] = (0.0, 0.0)
        self._cmd_at = -math.inf
        self._sent: Tuple[float, float] = (0.0, 0.0)
        self._last_step: Optional[float] = None
        self._armed_on: Optional[int] = None   # activation the last step was armed under
        self._armed_since = -math.inf           # its active_since
        self._link_healthy = False
        self.foreign: Dict[str, int] = {}
        self.last = GuardOutput(0.0, 0.0, False, FAULT_NOT_ARMED, 'no step yet')

    # -- inputs --------------------------------------------------------------------------------
    def gate(self, state: int, stamp: float, active_since: float, activation: int,
             now: float) -> None:
        """A gate heartbeat (ControlStatus) received at ``now``."""
        self._gate = _Gate(int(state), stamp, now, active_since, int(activation))

    def estop(self, engaged: bool, now: float) -> None:
        """The latched /headchair/estop."""
        if engaged:
            self._fault(now, 'E-stop engaged')
        self._estop = bool(engaged)

    def command(self, u: float, omega: float, now: float) -> bool:
        """A command from the expected controller; non-finite values become a zero command."""
        ok = math.isfinite(u) and math.isfinite(omega)
        self._cmd, self._cmd_at = ((float(u), float(omega)) if ok else (0.0, 0.0)), now
        return ok

    def reject_foreign(self, node: str, now: float) -> int:
        """A command that the expected controller did not send.

        Dropped, counted, and a fault stop (the chair holds zero until a fresh activation).
        Returns that node's count.
        """
        self.foreign[node] = self.foreign.get(node, 0) + 1
        self._fault(now, f'foreign publisher {node} on the command topic')
        return self.foreign[node]

    # -- output --------------------------------------------------------------------------------
    def step(self, now: float, link_healthy: bool = True) -> GuardOutput:
        """The velocity to apply at ``now``.

        The caller sends exactly this (zero when the link is down, where nothing reaches the
        chair and the ramp restarts from zero).
        """
        c = self.config
        dt = 0.0 if self._last_step is None else min(max(now - self._last_step, 0.0), MAX_RAMP_DT)
        self._last_step = now
        cmd_fresh = 0.0 <= now - self._cmd_at <= c.cmd_timeout
        faults = 0 if cmd_fresh else FAULT_CMD_TIMEOUT
        if not link_healthy:
            self._link_healthy = False
            self._fault(now, 'link to the chair not healthy')
        elif not self._link_healthy:
            self._link_healthy = True
            self.armed_after = max(self.armed_after, now)
            self.fault_reason = 'link to the chair (re)established'
        if self._estop:
            self._fault(now, 'E-stop engaged')
        if not cmd_fresh:
            self._fault(now, f'no command from the controller for {c.cmd_timeout:.2f} s')
        gate_reason = self._gate_problem(now)
        if gate_reason is not None and gate_reason.startswith('gate heartbeat'):
            self._fault(now, gate_reason)
        reason = gate_reason if gate_reason is not None else self._arming_problem()
        if reason is None and self._cmd_at < self.armed_after:
            # A command from before the last fault stop or reconnection (sent while the link was
            # down) is never applied after it: only one received since then may move the chair.
            reason = 'waiting for a command newer than the last stop'
        if reason is not None:
            self._armed_on = None
            self._sent = (0.0, 0.0)
            self.last = GuardOutput(0.0, 0.0, False, faults | FAULT_NOT_ARMED, reason)
            return self.last
        g = self._gate
        assert g is not None
        grow = g.state == GATE_ACTIVE
        if grow:
            self._armed_on, self._armed_since = g.activation, g.active_since
        u = _ramp(self._sent[0], self._cmd[0], c.max_linear_acceleration * dt, grow)
        w = _ramp(self._sent[1], self._cmd[1], c.max_angular_acceleration * dt, grow)
        self._sent = (u, w)
        self.last = GuardOutput(u, w, True, faults, '')
        return self.last

    # -- rules ---------------------------------------------------------------------------------
    def _fault(self, now: float, reason: str) -> None:
        """A fault stop at ``now``: motion resumes only under an activation that begins later."""
        if now >= self.armed_after:
            self.armed_after = now
            self.fault_reason = reason

    def _gate_problem(self, now: float) -> Optional[str]:
        """Rule 1: why the gate does not authorise motion now (None if it does)."""
        g, timeout = self._gate, self.config.gate_timeout
        if g is None:
            return 'gate heartbeat never received'
        age = now - g.stamp
        if not -timeout <= age <= timeout:
            return f'gate heartbeat stale (stamp {age:.2f} s old)'
        if now - g.received > timeout:
            return f'gate heartbeat stale (received {now - g.received:.2f} s ago)'
        if self._authorising_since(g) is None:
            name = GATE_STATE_NAMES[g.state] if g.state < len(GATE_STATE_NAMES) else g.state
            return f'gate {name}'
        return None

    def _authorising_since(self, g: _Gate) -> Optional[float]:
        """Start of the activation that would authorise motion.

        The current one while ACTIVE; while STOPPING, the one this guard was already armed
        under (ramping down).
        """
        if g.state == GATE_ACTIVE:
            return g.active_since
        if g.state == GATE_STOPPING and self._armed_on == g.activation:
            return self._armed_since
        return None

    def _arming_problem(self) -> Optional[str]:
        """Rule 3: the activation must have begun after the last link-up or fault stop."""
        g = self._gate
        assert g is not None
        since = self._authorising_since(g)
        if since is not None and since > self.armed_after:
            return None
        return (f'activation {g.activation} began before the last link-up or fault stop '
                f'({self.fault_reason}): waiting for a fresh activation')
