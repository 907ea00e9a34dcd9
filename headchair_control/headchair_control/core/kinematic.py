"""Kinematic head-to-velocity law (paper Eq. 30-31) with the alpha gate and the beta dead zone.

Sign convention (REP 103): the head turned to the user's own left gives beta > 0, and the chair
must turn left, omega > 0. The paper writes omega_ref = -k tanh(psi_tilde) with
psi_tilde = beta - psi; with psi' = omega that law drives psi *away* from beta, so its minus sign
belongs to the other error convention (psi - beta) of its reference 40. Here
psi_tilde = beta - psi and omega_ref = +k tanh(psi_tilde), which makes psi converge to beta.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Optional, Tuple

from headchair_control.core.errors import ControlError


class CameraMount(Enum):
    """Where the camera is fixed, which decides what the head yaw beta is relative to."""

    CHAIR = 'chair'   # beta is already relative to the chair: psi_tilde = beta
    WORLD = 'world'   # beta is a heading in the world: psi_tilde = beta - psi (psi from /odom)


@dataclass(frozen=True)
class KinematicParams:
    """Constants of the kinematic law (angles in rad, relative to the calibrated neutral).

    Attributes:
        k: angular gain (rad/s); |omega_ref| < k.
        v: linear speed with the head straight and forward (m/s).
        camera_mount: see CameraMount.
        alpha_go: the head must pitch forward above this to start moving (rad).
        alpha_stop: moving stops when the pitch falls below this (rad); < alpha_go (hysteresis).
        beta_dead_zone: |psi_tilde| below this commands no turn; outside it the error is shifted
            by the dead zone so omega_ref starts from 0 continuously (rad).
    """

    k: float = 4.0
    v: float = 0.1
    camera_mount: CameraMount = CameraMount.CHAIR
    alpha_go: float = math.radians(5.0)
    alpha_stop: float = math.radians(2.0)
    beta_dead_zone: float = math.radians(4.0)

    def __post_init__(self) -> None:
        for name in ('k', 'v', 'alpha_go', 'alpha_stop', 'beta_dead_zone'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ControlError(f'{name} must be finite and >= 0, got {value}')
        if self.alpha_stop >= self.alpha_go:
            raise ControlError(f'alpha_stop ({self.alpha_stop} rad) must be below alpha_go '
                               f'({self.alpha_go} rad), or noise toggles motion')


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi] (rad)."""
    return math.atan2(math.sin(a), math.cos(a))


def dead_zone(x: float, width: float) -> float:
    """Shifted dead zone: 0 inside +-width, x -+ width outside (continuous at the edges)."""
    return math.copysign(max(0.0, abs(x) - width), x)


def orientation_error(beta: float, psi: Optional[float], mount: CameraMount) -> float:
    """psi_tilde (rad): beta itself for a chair-mounted camera, beta - psi for a world one."""
    if mount is CameraMount.CHAIR:
        return beta
    if psi is None:
        raise ControlError('camera_mount=world needs the chair heading psi from /odom')
    return wrap_angle(beta - psi)


class AlphaGate:
    """Forward/stop decision on the pitch with hysteresis, so noise near 0 cannot toggle motion."""

    def __init__(self, go: float, stop: float) -> None:
        if stop >= go:
            raise ControlError(f'alpha gate stop ({stop}) must be below go ({go})')
        self._go, self._stop = go, stop
        self.forward = False

    def update(self, alpha: float) -> bool:
        """Feed the pitch relative to neutral (rad); return True while the head commands forward."""
        if self.forward and alpha < self._stop:
            self.forward = False
        elif not self.forward and alpha > self._go:
            self.forward = True
        return self.forward

    def reset(self) -> None:
        """Close the gate (after a stop or a re-arm, forward needs a fresh tilt above go)."""
        self.forward = False


def velocity_reference(psi_tilde: float, forward: bool, p: KinematicParams) -> Tuple[float, float]:
    """(u_ref, omega_ref) from the orientation error and the alpha gate (m/s, rad/s).

    The dead zone is applied to psi_tilde. u_ref never goes negative: the paper's V cos psi_tilde
    would reverse a world-mounted chair for |psi_tilde| > 90 deg, and backing up blind is unsafe.
    """
    e = dead_zone(psi_tilde, p.beta_dead_zone)
    # Eq. 30 (sign per REP 103, see module docstring): omega_ref = k tanh(psi_tilde)
    omega_ref = p.k * math.tanh(e)
    # Eq. 31: u_ref = V cos(psi_tilde) if alpha > 0, 0 otherwise (clamped at 0: no reversing)
    u_ref = p.v * max(0.0, math.cos(e)) if forward else 0.0
    return u_ref, omega_ref
