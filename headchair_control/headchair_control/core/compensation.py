"""Inverse-dynamics compensation (paper Eq. 32-34) and the filtered reference derivative.

Only the inverse of the Eq. 29 model appears here (what the control law needs); the forward model
that the chair obeys lives in headchair_sim and is used by the tests, never by the runtime.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

from headchair_control.core.errors import ControlError

#: Identified dynamic parameters of the paper's chair (section 3): theta_1 .. theta_6.
PAPER_THETA: Tuple[float, float, float, float, float, float] = (
    0.4087, 0.1925, 0.0047, 1.0042, 0.0044, 0.8744)
#: The paper's experimental gains (k_u, k_omega) (1/s). Not the default: with them a 30 % error
#: in theta_6 makes the angular loop unstable (see docs/control.md).
PAPER_GAINS: Tuple[float, float] = (0.9, 0.2)


@dataclass(frozen=True)
class CompensationParams:
    """Gains and model of the dynamic controller.

    Attributes:
        theta: theta_1..theta_6 of Eq. 29 (theta_1, theta_2 in s; the others unitless).
        k_u: linear tracking gain (1/s): the velocity error decays as exp(-k_u t).
        k_omega: angular tracking gain (1/s). The loop stays stable under a model error only
            while theta_2 k_omega > theta_6 (estimated) - theta_6 (true), and likewise
            theta_1 k_u > theta_4 error; the defaults keep +-30 % errors inside that margin.
    """

    theta: Tuple[float, float, float, float, float, float] = PAPER_THETA
    k_u: float = 5.0
    k_omega: float = 8.0

    def __post_init__(self) -> None:
        if len(self.theta) != 6 or not all(math.isfinite(t) for t in self.theta):
            raise ControlError(f'theta needs 6 finite values, got {self.theta}')
        if self.theta[0] <= 0.0 or self.theta[1] <= 0.0:
            raise ControlError(f'theta_1, theta_2 must be > 0, got {self.theta[:2]}')
        if not (self.k_u > 0.0 and self.k_omega > 0.0):
            raise ControlError(f'k_u, k_omega must be > 0, got {self.k_u}, {self.k_omega}')


def sigma(ref: float, ref_dot: float, measured: float, gain: float) -> float:
    """Desired acceleration: sigma = ref' + gain (ref - measured) (Eq. 34's sigma_1, sigma_2)."""
    return ref_dot + gain * (ref - measured)


def compensate(u: float, omega: float, sigma_1: float, sigma_2: float,
               theta: Tuple[float, ...]) -> Tuple[float, float]:
    """Velocity commands (u_ref^d, omega_ref^d) that make the Eq. 29 chair accelerate by sigma."""
    t1, t2, t3, t4, t5, t6 = theta
    # Eq. 33/34: u_cmd = th1 s1 - th3 w^2 + th4 u ; w_cmd = th2 s2 + th5 u w + th6 w
    return (t1 * sigma_1 - t3 * omega * omega + t4 * u,
            t2 * sigma_2 + t5 * u * omega + t6 * omega)


class FilteredDerivative:
    """Finite-difference derivative followed by a first-order low-pass (time constant tau, s).

    Raw differences of a 50 Hz reference are noisy and a step gives one huge sample; the low-pass
    keeps the area of that pulse (unit DC gain) while bounding its height to jump / tau.
    """

    def __init__(self, tau: float) -> None:
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ControlError(f'derivative filter tau must be finite and >= 0, got {tau}')
        self._tau = tau
        self._prev: float = 0.0
        self._value: float = 0.0
        self._primed = False

    @property
    def value(self) -> float:
        """Latest filtered derivative (unit of the signal per s)."""
        return self._value

    def reset(self, x: float) -> None:
        """Restart from ``x`` with zero derivative (bumpless restart after a stop)."""
        self._prev, self._value, self._primed = x, 0.0, True

    def update(self, x: float, dt: float) -> float:
        """Feed the next sample after ``dt`` seconds (> 0) and return the filtered derivative."""
        if dt <= 0.0:
            raise ControlError(f'dt must be > 0, got {dt}')
        if not self._primed:
            self.reset(x)
            return 0.0
        raw = (x - self._prev) / dt
        self._prev = x
        self._value += dt / (self._tau + dt) * (raw - self._value)
        return self._value
