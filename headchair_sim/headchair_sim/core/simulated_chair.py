"""The chair sim_node simulates: Eq. 28-29 plant, /cmd_vel dead-man timeout, measurement noise."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from headchair_sim.core.dynamics import ChairParams, ChairPose, step


@dataclass(frozen=True)
class SimSample:
    """One published state: base_link (wheel-axle midpoint) pose and measured velocities.

    Attributes:
        x, y (m), yaw (rad): pose of the axle midpoint in odom (the model's point of interest h
            sits ``a`` metres ahead of it).
        u (m/s), omega (rad/s): measured velocities, noise included.
        stale: True when zero is applied because the command timed out.
    """

    x: float
    y: float
    yaw: float
    u: float
    omega: float
    stale: bool


class SimulatedChair:
    """Paper chair driven by timestamped velocity commands (u_ref^d, omega_ref^d)."""

    def __init__(self, params: ChairParams = ChairParams(), cmd_timeout: float = 0.5,
                 velocity_noise: Tuple[float, float] = (0.0, 0.0),
                 delta: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
                 start: Tuple[float, float, float] = (0.0, 0.0, 0.0), seed: int = 0) -> None:
        """Start: base_link pose (x m, y m, yaw rad); delta: (dx, dy m/s, du m/s^2, dw rad/s^2)."""
        if cmd_timeout <= 0.0:
            raise ValueError(f'cmd_timeout must be > 0 s, got {cmd_timeout}')
        if len(velocity_noise) != 2 or min(velocity_noise) < 0.0:
            raise ValueError(f'velocity_noise needs 2 values >= 0, got {velocity_noise}')
        if len(delta) != 4 or not all(math.isfinite(d) for d in delta):
            raise ValueError(f'delta needs 4 finite values, got {delta}')
        self.params = params
        self.cmd_timeout = cmd_timeout
        self.noise = np.asarray(velocity_noise, dtype=float)
        self.delta = tuple(float(d) for d in delta)
        x, y, yaw = start
        self.pose = ChairPose(x + params.a * math.cos(yaw), y + params.a * math.sin(yaw), yaw)
        self._rng = np.random.default_rng(seed)
        self._cmd = (0.0, 0.0)
        self._cmd_at = -math.inf
        self._t: Optional[float] = None

    def set_command(self, u: float, omega: float, now: float) -> bool:
        """Command received at ``now`` (s); non-finite values are refused (the caller stops)."""
        if not (math.isfinite(u) and math.isfinite(omega)):
            return False
        self._cmd, self._cmd_at = (float(u), float(omega)), now
        return True

    def _fresh(self, now: float) -> bool:
        return now - self._cmd_at <= self.cmd_timeout

    def command_at(self, now: float) -> Tuple[float, float]:
        """Applied input: the latest command unless stale, then zero.

        No E-stop or gate here: they are CommandGuard's, upstream of this model.
        """
        return self._cmd if self._fresh(now) else (0.0, 0.0)

    def advance(self, now: float) -> SimSample:
        """Integrate from the previous call to ``now`` (s) and return the state there."""
        stale = not self._fresh(now)
        if self._t is not None and now > self._t:
            u, w = self.command_at(self._t)
            self.pose = step(self.pose, u, w, now - self._t, self.params,
                             self.delta)  # type: ignore[arg-type]
        self._t = now if self._t is None else max(self._t, now)
        p, a = self.pose, self.params.a
        noise = self._rng.normal(0.0, 1.0, 2) * self.noise if self.noise.any() else (0.0, 0.0)
        return SimSample(p.x - a * math.cos(p.psi), p.y - a * math.sin(p.psi), p.psi,
                         p.u + float(noise[0]), p.omega + float(noise[1]), stale)
