"""Closed-loop step responses of the dynamic side on an injected chair model, and their metrics.

The plant is passed in (headchair_sim's Eq. 29 model in the tests and the bench script), so the
runtime package never depends on the simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Tuple

import numpy as np

from headchair_control.core.drive import DriveController, DriveParams
from headchair_control.core.errors import ControlError

#: plant(u, omega, u_cmd, omega_cmd, dt) -> (u, omega) after dt seconds.
Plant = Callable[[float, float, float, float, float], Tuple[float, float]]


@dataclass(frozen=True)
class StepTrace:
    """Sampled closed loop: time (s), measured u (m/s), omega (rad/s), and the commands sent."""

    t: np.ndarray
    u: np.ndarray
    omega: np.ndarray
    u_cmd: np.ndarray
    omega_cmd: np.ndarray


@dataclass(frozen=True)
class StepMetrics:
    """Classic step metrics; "final" is the mean of the last 10 % of the trace.

    rise_time: 10 % to 90 % of the final value (s); overshoot: peak beyond the final value (% of
    it); steady_state_error: target minus final value (% of the target).
    """

    rise_time: float
    overshoot: float
    steady_state_error: float


def simulate_step(params: DriveParams, plant: Plant, u_ref: float, omega_ref: float,
                  duration: float, rate: float = 50.0) -> StepTrace:
    """Step the reference from rest to (u_ref, omega_ref) at t=0 and run the loop at ``rate``."""
    if rate <= 0.0 or duration <= 0.0:
        raise ControlError(f'rate and duration must be > 0, got {rate}, {duration}')
    ctl = DriveController(params)
    ctl.set_permission(True, 'step response: the gate is taken as ACTIVE')
    dt = 1.0 / rate
    n = int(round(duration * rate)) + 1
    out = np.zeros((n, 5))
    u = w = 0.0
    for i in range(n):
        t = i * dt
        ctl.set_odometry(t, u, w)
        ctl.set_reference(t, u_ref, omega_ref)
        cmd = ctl.tick(t)
        out[i] = (t, u, w, cmd.u_cmd, cmd.omega_cmd)
        u, w = plant(u, w, cmd.u_cmd, cmd.omega_cmd, dt)
    return StepTrace(out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4])


def step_metrics(t: np.ndarray, y: np.ndarray, target: float) -> StepMetrics:
    """Rise time, overshoot and steady-state error of ``y`` against a step to ``target``."""
    if target == 0.0 or len(t) != len(y) or len(t) < 10:
        raise ControlError('need a non-zero target and >= 10 matching samples')
    y = np.asarray(y, dtype=float)
    final = float(y[-max(1, len(y) // 10):].mean())
    if final * target <= 0.0:
        return StepMetrics(math.nan, math.nan, (1.0 - final / target) * 100.0)
    s = y / final

    def first_crossing(level: float) -> float:
        idx = np.flatnonzero(s >= level)
        return float(t[idx[0]]) if idx.size else math.nan

    rise = first_crossing(0.9) - first_crossing(0.1)
    overshoot = max(0.0, float(s.max()) - 1.0) * 100.0
    return StepMetrics(rise, overshoot, (1.0 - final / target) * 100.0)
