"""Unicycle wheelchair model of the paper (Eq. 28-29) and its integrator.

The same model drives ``sim_node``, the serial ``chair_emulator`` and the control tests, so the
plant a controller is tested on is exactly the plant the paper identified.
State: pose (x, y, psi) of the point of interest h at distance ``a`` ahead of the wheel axle, and
the body velocities (u, omega). Inputs: the velocity commands (u_ref^d, omega_ref^d) sent to the
chair's own low-level velocity loop, which is what Eq. 29 models.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Tuple

import numpy as np

#: Identified dynamic parameters of the paper's chair (section 3): theta_1 .. theta_6.
PAPER_THETA: Tuple[float, float, float, float, float, float] = (
    0.4087, 0.1925, 0.0047, 1.0042, 0.0044, 0.8744)


@dataclass(frozen=True)
class ChairParams:
    """Model constants.

    Attributes:
        theta: dynamic parameters theta_1..theta_6 (Eq. 29); theta_1, theta_2 in s, others unitless.
        a: distance of the point of interest ahead of the traction-wheel axle (m).
        max_step: largest internal integration step (s); 1/200 s keeps RK4 far below the
            model's fastest time constant (theta_2/theta_6 ~ 0.22 s).
    """

    theta: Tuple[float, float, float, float, float, float] = PAPER_THETA
    a: float = 0.2
    max_step: float = 1.0 / 200.0

    def __post_init__(self) -> None:
        if len(self.theta) != 6:
            raise ValueError(f'theta needs 6 values, got {len(self.theta)}')
        if self.theta[0] <= 0.0 or self.theta[1] <= 0.0:
            raise ValueError(f'theta_1 and theta_2 must be > 0, got {self.theta[:2]}')
        if not 0.0 < self.max_step <= 0.05:
            raise ValueError(f'max_step must be in (0, 0.05] s, got {self.max_step}')

    def scaled(self, factors: Tuple[float, ...]) -> 'ChairParams':
        """Return a copy with theta multiplied element-wise (model-mismatch studies)."""
        if len(factors) != 6:
            raise ValueError(f'need 6 scale factors, got {len(factors)}')
        return replace(self, theta=tuple(t * f for t, f in zip(self.theta, factors)))


@dataclass(frozen=True)
class ChairPose:
    """Pose of the point of interest in the odom frame and body velocities.

    Attributes:
        x, y: position (m). psi: heading (rad, REP 103: counter-clockwise positive).
        u: linear velocity (m/s). omega: angular velocity (rad/s).
    """

    x: float = 0.0
    y: float = 0.0
    psi: float = 0.0
    u: float = 0.0
    omega: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.psi, self.u, self.omega], dtype=float)

    @staticmethod
    def from_array(s: np.ndarray) -> 'ChairPose':
        return ChairPose(float(s[0]), float(s[1]), float(s[2]), float(s[3]), float(s[4]))


def kinematics_rate(psi: float, u: float, omega: float, a: float,
                    delta_x: float = 0.0, delta_y: float = 0.0) -> Tuple[float, float, float]:
    """Time derivative of the pose of the point of interest (x', y', psi')."""
    c, s = math.cos(psi), math.sin(psi)
    # Eq. 28: [x'; y'; psi'] = [[cos psi, -a sin psi], [sin psi, a cos psi], [0, 1]] [u; omega]
    #         + delta
    return c * u - a * s * omega + delta_x, s * u + a * c * omega + delta_y, omega


def dynamics_rate(u: float, omega: float, u_cmd: float, omega_cmd: float,
                  theta: Tuple[float, ...], delta_u: float = 0.0,
                  delta_omega: float = 0.0) -> Tuple[float, float]:
    """Acceleration (u', omega') of the chair under the velocity commands (u_ref^d, omega_ref^d)."""
    t1, t2, t3, t4, t5, t6 = theta
    # Eq. 29: u' = th3/th1 w^2 - th4/th1 u + u_cmd/th1 ; w' = -th5/th2 u w - th6/th2 w + w_cmd/th2
    u_dot = (t3 * omega * omega - t4 * u + u_cmd) / t1 + delta_u
    omega_dot = (-t5 * u * omega - t6 * omega + omega_cmd) / t2 + delta_omega
    return u_dot, omega_dot


def _state_rate(s: np.ndarray, u_cmd: float, omega_cmd: float, p: ChairParams,
                delta: Tuple[float, float, float, float]) -> np.ndarray:
    xd, yd, psid = kinematics_rate(s[2], s[3], s[4], p.a, delta[0], delta[1])
    ud, wd = dynamics_rate(s[3], s[4], u_cmd, omega_cmd, p.theta, delta[2], delta[3])
    return np.array([xd, yd, psid, ud, wd])


def step(pose: ChairPose, u_cmd: float, omega_cmd: float, dt: float, params: ChairParams,
         delta: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)) -> ChairPose:
    """Advance the model by ``dt`` seconds with commands held constant (RK4, sub-stepped).

    Args:
        pose: state at the start of the step.
        u_cmd: linear velocity command u_ref^d (m/s).
        omega_cmd: angular velocity command omega_ref^d (rad/s).
        dt: step length (s), >= 0.
        params: model constants.
        delta: disturbances (delta_x, delta_y in m/s; delta_u in m/s^2; delta_omega in rad/s^2).
    """
    if dt < 0.0 or not math.isfinite(dt):
        raise ValueError(f'dt must be finite and >= 0, got {dt}')
    if not (math.isfinite(u_cmd) and math.isfinite(omega_cmd)):
        raise ValueError(f'commands must be finite, got ({u_cmd}, {omega_cmd})')
    n = max(1, math.ceil(dt / params.max_step - 1e-9))
    h = dt / n
    s = pose.as_array()
    for _ in range(n):
        k1 = _state_rate(s, u_cmd, omega_cmd, params, delta)
        k2 = _state_rate(s + 0.5 * h * k1, u_cmd, omega_cmd, params, delta)
        k3 = _state_rate(s + 0.5 * h * k2, u_cmd, omega_cmd, params, delta)
        k4 = _state_rate(s + h * k3, u_cmd, omega_cmd, params, delta)
        s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    s[2] = math.atan2(math.sin(s[2]), math.cos(s[2]))
    return ChairPose.from_array(s)


def steady_state_velocity(u_cmd: float, omega_cmd: float, theta: Tuple[float, ...] = PAPER_THETA,
                          iterations: int = 50) -> Tuple[float, float]:
    """Velocities the chair settles at under constant commands (fixed point of Eq. 29)."""
    t1, t2, t3, t4, t5, t6 = theta
    u, w = 0.0, 0.0
    for _ in range(iterations):
        u = (u_cmd + t3 * w * w) / t4
        w = omega_cmd / (t6 + t5 * u)
    return u, w
