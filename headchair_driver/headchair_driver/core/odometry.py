"""Dead-reckoned pose of the wheel-axle midpoint (base_link) from measured u and omega."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Odometry:
    """Planar pose in the odom frame (m, m, rad) integrated exactly along circular arcs.

    The chair reports body velocities, not wheel ticks, so integrating them over each telemetry
    interval with constant (u, omega) is the best estimate the driver can make.
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    max_dt: float = 0.1  # s; longer gaps (link lost) are not bridged by extrapolation

    def update(self, u: float, omega: float, dt: float) -> None:
        """Advance by ``dt`` seconds at constant u (m/s), omega (rad/s)."""
        if not 0.0 < dt <= self.max_dt:
            return
        dpsi = omega * dt
        if abs(dpsi) < 1e-9:
            mid = self.yaw + 0.5 * dpsi
            dx, dy = u * dt * math.cos(mid), u * dt * math.sin(mid)
        else:
            r = u / omega
            dx = r * (math.sin(self.yaw + dpsi) - math.sin(self.yaw))
            dy = -r * (math.cos(self.yaw + dpsi) - math.cos(self.yaw))
        self.x += dx
        self.y += dy
        self.yaw = math.atan2(math.sin(self.yaw + dpsi), math.cos(self.yaw + dpsi))
