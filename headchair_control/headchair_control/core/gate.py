"""Safety gate of the kinematic side: calibration, enable, estop and the head-validity watchdog.

The gate owns the decision *whether* the head may command motion; the kinematic law (Eq. 30-31)
only says *what* it commands. Every output carries the state and a human-readable reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, IntEnum
from typing import Dict, Optional, Tuple

from headchair_control.core.calibration import Neutral
from headchair_control.core.errors import ControlError
from headchair_control.core.kinematic import (AlphaGate, CameraMount, KinematicParams,
                                              orientation_error, velocity_reference)


class GateState(IntEnum):
    """Same numbers as headchair_msgs/ControlStatus STATE_* (converted 1:1)."""

    UNCALIBRATED = 0
    DISABLED = 1
    WAIT_NEUTRAL = 2
    ACTIVE = 3
    STOPPING = 4
    ESTOP = 5


class _Mode(Enum):
    WAITING = 'waiting'   # enabled but not following the head: needs a pose near neutral
    ACTIVE = 'active'     # following the head
    LOST = 'lost'         # head lost while active: fading to zero, then WAITING


@dataclass(frozen=True)
class GateParams:
    """Watchdog constants (s, rad).

    Every time here is on the clock of the camera stamps (the node's clock): a pose counts from
    the moment its frame was taken, not from when it arrived.

    Attributes:
        head_timeout: the reference is exactly zero this long after the camera stamp of the last
            valid pose.
        loss_ramp: length of the linear fade that ends at that deadline (also after an invalid
            pose, whose fade starts at its own camera stamp). The fade therefore starts
            head_timeout - loss_ramp after the last valid frame was taken.
        max_head_age: a valid pose whose camera stamp is older than this when it arrives is
            refused (a backlog after a freeze, a stalled stage): it never steers.
        chair_fault_grace: while following, a later stage holding the chair at zero (the chair
            end: not armed, link, command timeout; dynamic_node: not following this activation)
            for longer than this ends the following; the head must come back near neutral (a new
            activation) before the chair moves again.
        neutral_tolerance: after a loss, enable or calibration, following resumes only once both
            |alpha - alpha_0| and |psi_tilde| (chair camera: |beta - beta_0|) are below this
            (no lurch).
        heading_timeout: camera_mount=world only: max age of the /odom heading.
    """

    head_timeout: float = 0.2
    loss_ramp: float = 0.06
    neutral_tolerance: float = math.radians(4.0)
    heading_timeout: float = 0.5
    max_head_age: float = 0.15
    chair_fault_grace: float = 0.3

    def __post_init__(self) -> None:
        if not 0.0 < self.loss_ramp <= self.head_timeout:
            raise ControlError(f'loss_ramp ({self.loss_ramp} s) must be in (0, head_timeout '
                               f'({self.head_timeout} s)]')
        if not 0.0 < self.max_head_age <= self.head_timeout:
            raise ControlError(f'max_head_age ({self.max_head_age} s) must be in (0, '
                               f'head_timeout ({self.head_timeout} s)]')
        if self.chair_fault_grace <= 0.0:
            raise ControlError('chair_fault_grace must be > 0')
        if self.neutral_tolerance <= 0.0 or self.heading_timeout <= 0.0:
            raise ControlError('neutral_tolerance and heading_timeout must be > 0')


@dataclass(frozen=True)
class GateOutput:
    """Velocity reference and the gate's state at one instant."""

    u_ref: float
    omega_ref: float
    state: GateState
    reason: str
    calibrated: bool
    enabled: bool
    estop: bool
    active_since: Optional[float] = None  # s, when the gate last entered ACTIVE (None if not)
    activation: int = 0                   # entries into ACTIVE so far


class SafetyGate:
    """Starts uncalibrated and disabled; motion only in ACTIVE, and every other state outputs 0."""

    def __init__(self, kin: KinematicParams, params: GateParams) -> None:
        self._kin, self._p = kin, params
        self._alpha_gate = AlphaGate(kin.alpha_go, kin.alpha_stop)
        self.neutral: Optional[Neutral] = None
        self.enabled = False
        self.estop = False
        self.calibrating = False
        self._mode = _Mode.WAITING
        self._note = 'not calibrated: call /headchair/calibrate with the head still and straight'
        self._wait_reason = 'waiting for the head near neutral'
        self._raw: Tuple[float, float] = (0.0, 0.0)
        self._zero_at = -math.inf
        self._psi: Optional[float] = None
        self._psi_t = -math.inf
        self._active_since: Optional[float] = None
        self.activation = 0
        self._held: Dict[str, Tuple[float, str]] = {}  # stage -> (since, what holds it at zero)
        self.stale_poses = 0

    # --- events -------------------------------------------------------------------------------
    def set_neutral(self, neutral: Neutral) -> None:
        """Adopt a calibration; following resumes only from a pose near the new neutral."""
        if self._kin.camera_mount is CameraMount.WORLD and neutral.psi is None:
            raise ControlError('camera_mount=world: the calibration needs the /odom heading')
        self.neutral = neutral
        self._wait()
        self._note = 'calibrated; call /headchair/enable to allow motion'

    def set_calibrating(self, on: bool) -> None:
        """While calibrating the output is zero."""
        self.calibrating = on
        if on:
            self._wait()

    def enable(self, on: bool) -> Tuple[bool, str]:
        """Handle /headchair/enable; return (accepted, message)."""
        if not on:
            self.enabled = False
            self._wait()
            self._note = 'disabled by request'
            return True, 'disabled'
        if self.estop:
            return False, 'refused: emergency stop engaged; release /headchair/estop first'
        if self.neutral is None:
            return False, 'refused: not calibrated; call /headchair/calibrate first'
        if not self.enabled:
            self.enabled = True
            self._wait()
        return True, 'enabled; motion starts once the head is near neutral'

    def set_estop(self, on: bool) -> None:
        """Estop true: zero at once and disabled; released: stays disabled until enabled again."""
        if on:
            self.estop, self.enabled = True, False
            self._wait()
        elif self.estop:
            self.estop = False
            self._note = 'emergency stop released; call /headchair/enable to resume'

    def on_heading(self, t: float, psi: float) -> None:
        """Chair heading from /odom (rad), used with camera_mount=world."""
        if math.isfinite(psi):
            self._psi, self._psi_t = psi, t

    def heading(self, t: float) -> Optional[float]:
        """Latest /odom heading if fresh at time ``t`` (rad), else None."""
        return self._psi if t - self._psi_t <= self._p.heading_timeout else None

    def on_stage_holding(self, t: float, stage: str, fault: Optional[str]) -> None:
        """A later stage's state: ``fault`` names what holds it at zero, None when nothing does."""
        if fault is None:
            self._held.pop(stage, None)
        elif stage not in self._held or self._held[stage][1] != fault:
            self._held[stage] = (t, fault)

    def on_head(self, t: float, alpha: float, beta: float, valid: bool,
                stamp: Optional[float] = None) -> bool:
        """Feed one fused head pose (rad, absolute) taken at camera time ``stamp`` (s; None: now).

        ``valid`` = alpha_valid and beta_valid. Returns False when the pose is refused as too old
        by its stamp (it then neither steers nor calibrates).
        """
        stamp = t if stamp is None or not math.isfinite(stamp) else stamp
        fresh = t - self._p.max_head_age <= stamp <= t + 0.05
        self._evaluate(t)  # a deadline that passed while nothing ran (a freeze) ends following
        if not (valid and math.isfinite(alpha) and math.isfinite(beta)):
            self._declare_loss(min(stamp, t) if fresh else t, 'head pose invalid (face lost?)')
            return fresh
        if not fresh:
            self.stale_poses += 1
            return False
        if self.neutral is None:
            return True
        d_alpha, d_beta = alpha - self.neutral.alpha, beta - self.neutral.beta
        psi_tilde = self._psi_tilde(t, d_beta)
        if psi_tilde is None:
            self._declare_loss(t, 'camera_mount=world: no fresh /odom heading')
            return
        if self._mode is not _Mode.ACTIVE:
            # Near neutral = no command from this pose: pitch near neutral and no turn error
            # (psi_tilde is beta - beta_0 on a chair camera; on a world camera the head must point
            # where the chair points, else resuming would swing the chair round).
            if not (self._following_allowed() and abs(d_alpha) <= self._p.neutral_tolerance
                    and abs(psi_tilde) <= self._p.neutral_tolerance):
                return True
            self._mode = _Mode.ACTIVE
            self._active_since = t
            self.activation += 1
            self._alpha_gate.reset()
        self._raw = velocity_reference(psi_tilde, self._alpha_gate.update(d_alpha), self._kin)
        self._zero_at = stamp + self._p.head_timeout
        return True

    # --- output -------------------------------------------------------------------------------
    def output(self, t: float) -> GateOutput:
        """Reference and state at time ``t`` (s); also advances the watchdog."""
        state, reason, scale = self._evaluate(t)
        u, w = (self._raw[0] * scale, self._raw[1] * scale) if scale > 0.0 else (0.0, 0.0)
        since = self._active_since if state is GateState.ACTIVE else None
        return GateOutput(u, w, state, reason, self.neutral is not None, self.enabled, self.estop,
                          since, self.activation)

    def _evaluate(self, t: float) -> Tuple[GateState, str, float]:
        if self.estop:
            return GateState.ESTOP, 'emergency stop engaged', 0.0
        if self.neutral is None:
            return GateState.UNCALIBRATED, self._note, 0.0
        if not self.enabled:
            return GateState.DISABLED, self._note, 0.0
        if self.calibrating:
            return GateState.WAIT_NEUTRAL, 'calibrating: hold the head still', 0.0
        if self._mode is _Mode.ACTIVE and self._kin.camera_mount is CameraMount.WORLD and (
                t - self._psi_t > self._p.heading_timeout):
            self._declare_loss(t, 'camera_mount=world: no fresh /odom heading')
        held = [f'{stage}: {what}' for stage, (since, what) in self._held.items()
                if t - max(since, self._active_since or -math.inf) > self._p.chair_fault_grace]
        if self._mode is _Mode.ACTIVE and held:
            self._wait()  # a later stage holds zero already: no fade to wait for
            self._wait_reason = (f'{"; ".join(held)} for more than '
                                 f'{self._p.chair_fault_grace:.2f} s; waiting for the head near '
                                 'neutral')
            return GateState.WAIT_NEUTRAL, self._wait_reason, 0.0
        scale = min(1.0, max(0.0, (self._zero_at - t) / self._p.loss_ramp))
        if self._mode is _Mode.ACTIVE and scale <= 0.0:
            self._mode, self._active_since = _Mode.LOST, None
            self._note = f'no valid head pose for {self._p.head_timeout:.2f} s'
        if self._mode is _Mode.ACTIVE:
            if scale < 1.0:
                return GateState.STOPPING, 'head pose late: fading the command out', scale
            return GateState.ACTIVE, 'following the head', 1.0
        if self._mode is _Mode.LOST and scale > 0.0:
            return GateState.STOPPING, f'{self._note}: ramping to zero', scale
        if self._mode is _Mode.LOST:
            self._mode, self._wait_reason = _Mode.WAITING, (
                f'{self._note}; waiting for the head near neutral')
        return GateState.WAIT_NEUTRAL, self._wait_reason, 0.0

    # --- helpers ------------------------------------------------------------------------------
    def _wait(self) -> None:
        """Stop following at once (zero output) until a pose near neutral arrives."""
        self._mode, self._raw, self._zero_at = _Mode.WAITING, (0.0, 0.0), -math.inf
        self._active_since = None
        self._wait_reason = 'waiting for the head near neutral'

    def _following_allowed(self) -> bool:
        return self.enabled and not self.estop and not self.calibrating

    def _declare_loss(self, t: float, why: str) -> None:
        """Start (or keep) the fade: zero at the latest loss_ramp from now."""
        self._zero_at = min(self._zero_at, t + self._p.loss_ramp)
        if self._mode is _Mode.ACTIVE:
            self._mode, self._note = _Mode.LOST, why
            self._active_since = None

    def _psi_tilde(self, t: float, d_beta: float) -> Optional[float]:
        if self._kin.camera_mount is CameraMount.CHAIR:
            return orientation_error(d_beta, None, CameraMount.CHAIR)
        if (self._psi is None or self.neutral is None or self.neutral.psi is None
                or t - self._psi_t > self._p.heading_timeout):
            return None
        return orientation_error(d_beta, self._psi - self.neutral.psi, CameraMount.WORLD)
