"""Velocity, acceleration and deceleration limits applied to the final command."""
from __future__ import annotations

import math
from dataclasses import dataclass

from headchair_control.core.errors import ControlError


@dataclass(frozen=True)
class AxisLimits:
    """Limits of one axis (linear: m/s, m/s^2; angular: rad/s, rad/s^2).

    Attributes:
        max_velocity: largest command magnitude in the positive direction.
        min_velocity: most negative command allowed (linear: 0 = never reverse).
        accel: largest rate at which |command| may grow.
        decel: largest rate at which |command| may shrink (braking may be harder than speeding
            up: the stop deadline depends on it).
    """

    max_velocity: float
    min_velocity: float
    accel: float
    decel: float

    def __post_init__(self) -> None:
        for name in ('max_velocity', 'accel', 'decel'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ControlError(f'{name} must be finite and > 0, got {v}')
        if not (math.isfinite(self.min_velocity) and self.min_velocity <= 0.0):
            raise ControlError(f'min_velocity must be finite and <= 0, got {self.min_velocity}')

    def clamp(self, x: float) -> float:
        """Clamp a velocity into [min_velocity, max_velocity]."""
        return min(self.max_velocity, max(self.min_velocity, x))

    def slew(self, previous: float, target: float, dt: float) -> float:
        """Move from ``previous`` toward ``target`` within one step of ``dt`` seconds.

        Growth of |x| is limited by accel, shrinking by decel; a sign change first decelerates to
        zero (at decel), then accelerates on the other side (at accel) within the same step.
        """
        if previous == 0.0 or (previous > 0.0) == (target > 0.0) or target == 0.0:
            if abs(target) >= abs(previous):
                step = self.accel * dt
            else:
                step = self.decel * dt
            return min(previous + step, max(previous - step, target))
        # Crossing zero: brake to zero first, then spend the remaining time accelerating.
        t_brake = abs(previous) / self.decel
        if t_brake >= dt:
            return math.copysign(abs(previous) - self.decel * dt, previous)
        rest = self.accel * (dt - t_brake)
        return math.copysign(min(abs(target), rest), target)


def limit_command(previous: float, target: float, dt: float, lim: AxisLimits) -> float:
    """Clamp ``target`` to the velocity bounds, then slew from ``previous`` (one control step)."""
    return lim.slew(previous, lim.clamp(target), dt)
