"""Dynamic-side supervisor: reference shaping, Eq. 32-34 compensation and the output safety layer.

The output of ``DriveController.tick`` is what goes to /cmd_vel, so every safety rule that must
hold on the wire is enforced here, after compensation: estop, non-finite inputs, stale /odom,
stale reference, velocity bounds and acceleration/deceleration limits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Optional, Tuple

from headchair_control.core.compensation import (CompensationParams, FilteredDerivative,
                                                 compensate, sigma)
from headchair_control.core.errors import ControlError
from headchair_control.core.limits import AxisLimits, limit_command


class DriveState(Enum):
    """Condition of the dynamic side; everything but TRACKING commands a stop."""

    TRACKING = 'tracking'          # following the reference (a zero reference stops the axis)
    ESTOP = 'estop'                # zero at once
    INVALID_INPUT = 'invalid'      # NaN/Inf in a reference or odometry: zero at once
    NO_ODOM = 'no_odom'            # /odom missing or stale: zero at once
    NO_REFERENCE = 'no_reference'  # reference missing or stale: ramp to zero at the decel limit
    NOT_PERMITTED = 'not_permitted'  # the gate does not allow motion: ramp to zero likewise


@dataclass(frozen=True)
class DriveParams:
    """Constants of the dynamic side (s, m/s, rad/s).

    Attributes:
        compensation: Eq. 32-34 gains and theta.
        linear, angular: command limits, applied after compensation.
        compensate: False sends the shaped reference itself (no dynamic compensation).
        derivative_tau: low-pass time constant of the reference derivative (s).
        odom_timeout: /odom older than this stops the chair at once (s).
        ref_timeout: a reference older than this ramps the chair to zero (s); its age counts from
            the camera stamp it carries when one is given, else from its arrival.
        max_dt: longest step the limits may integrate over after a stalled loop (s).
    """

    compensation: CompensationParams = field(default_factory=CompensationParams)
    linear: AxisLimits = field(default_factory=lambda: AxisLimits(0.2, 0.0, 0.5, 2.0))
    angular: AxisLimits = field(default_factory=lambda: AxisLimits(0.6, -0.6, 1.5, 10.0))
    compensate: bool = True
    derivative_tau: float = 0.05
    odom_timeout: float = 0.5
    ref_timeout: float = 0.2
    max_dt: float = 0.1

    def __post_init__(self) -> None:
        for name in ('derivative_tau', 'odom_timeout', 'ref_timeout', 'max_dt'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0) or (name != 'derivative_tau' and v == 0.0):
                raise ControlError(f'{name} must be finite and > 0 (tau >= 0), got {v}')


@dataclass(frozen=True)
class DriveOutput:
    """One control step: the command for /cmd_vel, the state and why."""

    u_cmd: float
    omega_cmd: float
    state: DriveState
    reason: str


class _Axis:
    """Reference shaping and derivative of one axis; 'stopped' while its reference is zero."""

    def __init__(self, lim: AxisLimits, tau: float) -> None:
        self.lim = lim
        self.ref = 0.0
        self.deriv = FilteredDerivative(tau)
        self.stopped = True
        self.out = 0.0

    def shape(self, raw: float, measured: float, dt: float) -> Optional[Tuple[float, float]]:
        """Rate-limit the reference; return (ref, ref') or None when the axis is asked to stop."""
        if raw == 0.0:
            self.stopped = True
            return None
        if self.stopped:  # bumpless restart from what the chair is doing now
            self.stopped = False
            self.ref = self.lim.clamp(measured)
            self.deriv.reset(self.ref)
        self.ref = limit_command(self.ref, raw, dt, self.lim)
        return self.ref, self.deriv.update(self.ref, dt)


class DriveController:
    """Feed inputs with ``set_*`` as they arrive; call ``tick`` at the fixed control rate."""

    def __init__(self, params: DriveParams) -> None:
        self._p = params
        self._lin = _Axis(params.linear, params.derivative_tau)
        self._ang = _Axis(params.angular, params.derivative_tau)
        self._ref: Optional[Tuple[float, float]] = None
        self._ref_t = -math.inf
        self._odom: Optional[Tuple[float, float]] = None
        self._odom_t = -math.inf
        self._estop = False
        self._permit: Tuple[bool, str] = (False, 'no permission from the gate yet')
        self._bad_ref: Optional[str] = None
        self._bad_odom: Optional[str] = None
        self._last_t: Optional[float] = None

    @property
    def params(self) -> DriveParams:
        return self._p

    def set_reference(self, t: float, u_ref: float, omega_ref: float,
                      stamp: Optional[float] = None) -> None:
        """Latest velocity reference (m/s, rad/s), received at ``t`` (s).

        Computed from the camera frame taken at ``stamp`` (s, same clock; None: count its age from
        ``t``). A reference older than the one held is ignored (a late duplicate cannot rewind it).
        """
        if not (math.isfinite(u_ref) and math.isfinite(omega_ref)):
            self._bad_ref = f'non-finite reference (u={u_ref}, omega={omega_ref})'
            self._ref = None
            return
        self._bad_ref = None
        when = t if stamp is None or not math.isfinite(stamp) else min(stamp, t)
        if self._ref is not None and when < self._ref_t:
            return
        self._ref, self._ref_t = (u_ref, omega_ref), when

    def set_permission(self, allowed: bool, reason: str) -> None:
        """Whether the gate allows motion (GatePermit); while not, the command ramps to zero."""
        self._permit = (allowed, reason)

    def set_odometry(self, t: float, u: float, omega: float) -> None:
        """Measured velocities (m/s, rad/s) received at time ``t`` (s)."""
        if not (math.isfinite(u) and math.isfinite(omega)):
            self._bad_odom = f'non-finite odometry (u={u}, omega={omega})'
            self._odom = None
            return
        self._bad_odom = None
        self._odom, self._odom_t = (u, omega), t

    def set_estop(self, on: bool) -> None:
        """Emergency stop: while true the command is zero."""
        self._estop = on

    def tick(self, t: float) -> DriveOutput:
        """Compute the command for time ``t`` (s)."""
        dt = min(self._p.max_dt, t - self._last_t) if self._last_t is not None else 0.0
        self._last_t = t
        if self._estop:
            return self._zero(DriveState.ESTOP, 'emergency stop engaged')
        if self._bad_ref or self._bad_odom:
            return self._zero(DriveState.INVALID_INPUT, str(self._bad_ref or self._bad_odom))
        if self._odom is None or t - self._odom_t > self._p.odom_timeout:
            why = 'no /odom received' if self._odom is None else \
                f'/odom stale for more than {self._p.odom_timeout:.2f} s'
            return self._zero(DriveState.NO_ODOM, why)
        if not self._permit[0]:
            return self._ramp(DriveState.NOT_PERMITTED, self._permit[1] + ': ramping to zero', dt)
        if self._ref is None or t - self._ref_t > self._p.ref_timeout:
            why = 'no velocity reference received' if self._ref is None else \
                f'velocity reference stale for more than {self._p.ref_timeout:.2f} s'
            return self._ramp(DriveState.NO_REFERENCE, why + ': ramping to zero', dt)
        if dt <= 0.0:
            return DriveOutput(self._lin.out, self._ang.out, DriveState.TRACKING, 'tracking')
        u, w = self._odom
        lin = self._lin.shape(self._ref[0], u, dt)
        ang = self._ang.shape(self._ref[1], w, dt)
        if self._p.compensate:
            th, c = self._p.compensation.theta, self._p.compensation
            s1 = sigma(lin[0], lin[1], u, c.k_u) if lin else 0.0
            s2 = sigma(ang[0], ang[1], w, c.k_omega) if ang else 0.0
            u_t, w_t = compensate(u, w, s1, s2, th)
        else:
            u_t, w_t = (lin[0] if lin else 0.0), (ang[0] if ang else 0.0)
        # A zero reference is a stop request: no compensation, straight to 0 at the decel limit.
        self._lin.out = limit_command(self._lin.out, u_t if lin else 0.0, dt, self._p.linear)
        self._ang.out = limit_command(self._ang.out, w_t if ang else 0.0, dt, self._p.angular)
        return DriveOutput(self._lin.out, self._ang.out, DriveState.TRACKING, 'tracking')

    def _zero(self, state: DriveState, reason: str) -> DriveOutput:
        self._lin.out = self._ang.out = 0.0
        self._lin.stopped = self._ang.stopped = True
        return DriveOutput(0.0, 0.0, state, reason)

    def _ramp(self, state: DriveState, reason: str, dt: float) -> DriveOutput:
        self._lin.stopped = self._ang.stopped = True
        self._lin.out = limit_command(self._lin.out, 0.0, dt, self._p.linear)
        self._ang.out = limit_command(self._ang.out, 0.0, dt, self._p.angular)
        return DriveOutput(self._lin.out, self._ang.out, state, reason)
