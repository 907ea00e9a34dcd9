"""What the caregiver's panel shows and who may press its buttons (no ROS, no web server).

Access model. Every control request (E-STOP, release, calibrate, enable, disable) carries a
token in the ``X-Headchair-Token`` header; reading the state and the image needs none
(view-only). On loopback (the default bind) the page itself carries the token, so the browser on
the chair's own computer just works; bound to another address (a tablet on the chair's own
network), the page does not: the token printed at start must be given in the page's address
(``#token=...``). A custom header also means a page from another site cannot press a button
through the browser (cross-origin requests with it need a CORS preflight, never granted here),
and on loopback the ``Host`` header must name the loopback address (a DNS-rebinding page has
another name). Wrong tokens are refused (403) and counted; the count is on the page and in the
log.
"""
from __future__ import annotations

import hmac
import ipaddress
import math
import secrets
from dataclasses import dataclass, field
from typing import Dict, Optional

__all__ = ['ACTIONS', 'Access', 'PanelState', 'is_loopback']

ACTIONS = ('estop', 'release', 'calibrate', 'enable', 'disable')
STATE_NAMES = {0: 'UNCALIBRATED', 1: 'DISABLED', 2: 'WAIT_NEUTRAL', 3: 'ACTIVE', 4: 'STOPPING',
               5: 'ESTOP'}


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` serves this computer only."""
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Access:
    """The token, the check of each control request, and the count of refusals."""

    def __init__(self, host: str, token: str = '', always_ask: bool = False) -> None:
        self.loopback = is_loopback(host)
        self.token = token or secrets.token_urlsafe(18)
        self.page_carries_token = self.loopback and not always_ask
        self.refused = 0

    def page_token(self) -> str:
        """The token the served page carries: only on loopback, unless asked to always ask."""
        return self.token if self.page_carries_token else ''

    def host_ok(self, host_header: str) -> bool:
        """On loopback, the Host header must name a loopback address (no DNS rebinding)."""
        if not self.loopback:
            return True
        name = host_header.rsplit(':', 1)[0].strip('[]') if host_header else ''
        return is_loopback(name)

    def check(self, presented: Optional[str]) -> bool:
        """True for the right token; anything else is refused and counted."""
        ok = presented is not None and hmac.compare_digest(presented.encode(), self.token.encode())
        if not ok:
            self.refused += 1
        return ok


def _num(x: Optional[float]) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass
class PanelState:
    """Everything the page shows, as the ROS side last heard it (None: nothing heard yet)."""

    beta: Optional[float] = None           # rad, fused head yaw (NaN/None: lost)
    alpha: Optional[float] = None          # rad, pitch
    head_valid: bool = False
    eyes: Optional[int] = None             # eyes vision measured in its last frame (0-2)
    vision_calibrated: Optional[bool] = None   # vision's latched calibration topic
    u: Optional[float] = None              # m/s commanded to the chair (cmd_vel)
    w: Optional[float] = None              # rad/s
    chair_u: Optional[float] = None        # m/s measured at the chair end
    chair_w: Optional[float] = None
    state: Optional[int] = None            # ControlStatus.STATE_*
    reason: str = ''
    calibrated: bool = False
    enabled: bool = False
    estop: Optional[bool] = None           # latched headchair/estop
    gesture: str = ''
    dead_zone: Dict[str, float] = field(default_factory=lambda: {
        'beta_dead_zone': math.radians(4.0), 'alpha_go': math.radians(5.0),
        'alpha_stop': math.radians(2.0)})
    image_frame: int = 0
    answer: str = ''                       # the last button's answer
    answer_ok: bool = True
    answer_seq: int = 0

    def set_answer(self, action: str, ok: bool, message: str) -> None:
        """The gate's answer to a button, shown on the page until the next one."""
        self.answer = f'{action}: {message}'
        self.answer_ok, self.answer_seq = ok, self.answer_seq + 1

    def to_json(self, refused: int, view_only: bool) -> dict:
        """The state as the page reads it (degrees for angles, None where unknown)."""
        deg = (lambda x: None if _num(x) is None else math.degrees(x))
        return {
            'beta_deg': deg(self.beta) if self.head_valid else None,
            'alpha_deg': deg(self.alpha) if self.head_valid else None,
            'eyes': self.eyes, 'vision_calibrated': self.vision_calibrated,
            'u': _num(self.u), 'w': _num(self.w),
            'chair_u': _num(self.chair_u), 'chair_w': _num(self.chair_w),
            'state': STATE_NAMES.get(self.state, 'NO CONTROL' if self.state is None else
                                     f'state {self.state}'),
            'reason': self.reason, 'calibrated': self.calibrated, 'enabled': self.enabled,
            'estop': self.estop, 'gesture': self.gesture,
            'dead_zone_deg': {k: math.degrees(v) for k, v in self.dead_zone.items()},
            'image_frame': self.image_frame,
            'answer': self.answer, 'answer_ok': self.answer_ok, 'answer_seq': self.answer_seq,
            'refused_tokens': refused, 'view_only': view_only,
        }
