"""Whether the kinematic gate allows motion now, judged from its stamped heartbeat.

dynamic_node follows a reference only while the gate's latest /headchair/gate_status is fresh by
its own header stamp, says ACTIVE, and became ACTIVE after this process's ``armed_after`` (its
start, and every stall of its control loop): a restarted or frozen dynamic_node never resumes
under an activation it did not see begin; the user's head must come back near neutral (a new
activation) or the user must enable again. While the gate fades (STOPPING) an activation already
followed may finish its fade. The same rule, stricter, is enforced again at the chair end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from headchair_control.core.errors import ControlError
from headchair_control.core.gate import GateState


@dataclass(frozen=True)
class _Beat:
    stamp: float          # s, the gate's clock when it published
    state: GateState
    active_since: float   # s, 0 while not ACTIVE
    activation: int


class GatePermit:
    """Feed ``on_status`` with each heartbeat and ``fault`` on every own fault stop."""

    def __init__(self, timeout: float, started_at: float, max_future: float = 0.05) -> None:
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise ControlError(f'gate timeout must be > 0, got {timeout}')
        self.timeout, self.max_future = timeout, max_future
        self.armed_after = started_at
        self.fault_reason = 'started'
        self._beat: Optional[_Beat] = None
        self._following: Optional[int] = None  # the activation being followed

    @property
    def following(self) -> int:
        """The gate activation being followed; 0 when none (dynamic_node's control_status)."""
        return self._following or 0

    def on_status(self, stamp: float, state: int, active_since: float, activation: int) -> None:
        """One /headchair/gate_status (times in s of the gate's clock)."""
        try:
            st = GateState(state)
        except ValueError:
            st = GateState.ESTOP  # an unknown state allows nothing
        self._beat = _Beat(stamp, st, active_since, activation)

    def fault(self, t: float, why: str) -> None:
        """An own fault stop at ``t``: only an activation that begins later may move the chair."""
        self.armed_after, self.fault_reason = max(self.armed_after, t), why
        self._following = None

    def check(self, t: float) -> Tuple[bool, str]:
        """(allowed, reason) at time ``t`` (s)."""
        b = self._beat
        if b is None:
            return self._deny('no heartbeat on /headchair/gate_status')
        age = t - b.stamp
        if not -self.max_future <= age <= self.timeout:
            return self._deny(f'gate heartbeat {age:.2f} s old (limit {self.timeout:.2f} s)')
        if b.state is GateState.ACTIVE:
            if b.active_since <= self.armed_after:
                return self._deny(f'gate activation {b.activation} began before the '
                                  f'last stop of dynamic_node ({self.fault_reason}): waiting '
                                  'for a new one '
                                  '(head back near neutral, or enable again)')
            self._following = b.activation
            return True, 'tracking'
        if b.state is GateState.STOPPING and self._following == b.activation:
            return True, 'gate fading the command out'
        return self._deny(f'gate {b.state.name}')

    def _deny(self, why: str) -> Tuple[bool, str]:
        self._following = None
        return False, why
