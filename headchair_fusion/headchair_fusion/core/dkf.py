"""Decentralized Kalman fusion of one head angle from several sources (paper 2.3, ref. [36]).

Each source is a local node with its own measurement variance (``variance``); the global state is
(angle, rate) with a constant-rate model driven by white angular acceleration, so that the
prediction is tight and each source's innovation says how well that source is doing. For linear
Gaussian nodes the decentralized filter's global estimate, P^-1 x = P_prior^-1 x_prior +
sum_i H^T R_i^-1 z_i, equals the sequential Kalman update with each source's (z_i, R_i) in turn,
which is how it is computed here (filterpy's KalmanFilter).
Beyond the paper: a relative source's (beta_f's) variance grows with the time since an absolute
source last updated the filter; innovations beyond a gate are rejected (and still feed the variance
recursion, so a failing source loses weight), except when the sources agree with each other on a
value the prediction cannot reach (a quick turn: the filter restarts from the absolute one); an
absolute source repeating one value is treated as frozen; and the output is invalid, never a held
or extrapolated value, once no absolute source has been accepted for ``max_gap_s`` (outliers are
bridged that long) or as soon as the absolute sources have reported nothing for longer than
``max_absent_s`` (a face or eyes gone: vision's eye tracker has already bridged the frames it
could, so extrapolating further would steer the chair on a constant-rate guess).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, NamedTuple, Optional

import numpy as np
from filterpy.kalman import KalmanFilter

from headchair_fusion.core.errors import ConfigError
from headchair_fusion.core.variance import VarianceMode, VarianceRecursion, make_variance

__all__ = ['SourceConfig', 'AngleFusionConfig', 'FusedAngle', 'AngleFusion']


# Stamps are float seconds (~2e-7 s resolution at today's epoch, and 1.3 - 1.2 > 0.1): a frame
# exactly one horizon later is not past it.
STAMP_EPS_S = 1e-5


@dataclass(frozen=True)
class SourceConfig:
    """One source of an angle.

    relative: the source accumulates increments (optical flow): its variance grows by
        ``drift_variance_per_s`` (rad^2/s) while no absolute source is accepted, and the change
        between its consecutive values also measures the angle's rate, with a standard deviation
        of ``step_std`` (rad per step), so that the prediction carries the flow's motion and a
        stuck absolute source shows up in its innovations. Its gain is known only to
        ``scale_std`` (a fraction): the flow's angles scale with a lever and pivot fitted per user,
        so its error grows with the distance it has travelled since it last agreed with an
        absolute source (within that source's std), and so does its variance.
    initial_variance / floor_variance: start and lower bound of its variance (rad^2).
    """

    name: str
    relative: bool = False
    initial_variance: float = math.radians(1.0) ** 2
    floor_variance: float = math.radians(0.3) ** 2
    drift_variance_per_s: float = math.radians(0.5) ** 2
    step_std: float = math.radians(0.4)  # measured on moving 3D heads: 0.38 deg rms at 30 fps
    max_step_gap_s: float = 0.1
    scale_std: float = 0.1  # measured on the 3D heads: |gain error| median 0.12, rms 0.17


@dataclass(frozen=True)
class AngleFusionConfig:
    """Fusion of one angle (rad, s).

    accel_std: standard deviation of the head's angular acceleration (rad/s^2) in the
        constant-rate model; too small lags on quick turns, too large passes noise through and
        blurs the innovations the variance recursion learns from.
    variance_mode / variance_lambda: the per-source recursion and its damping factor.
    gate_sigma: innovations beyond this many standard deviations are rejected.
    max_gap_s: no accepted measurement, or no accepted absolute one when the angle has an
        absolute source, for longer (s of stamp time) -> output invalid.
    max_absent_s: the absolute sources present (valid, not frozen) on no frame for longer than
        this (s of stamp time) -> output invalid; 0 = the first frame without one is invalid.
    frozen_frames: this many bit-identical values in a row -> the source is frozen (0 = off).
    max_rejects: consecutive steps with every measurement gated -> re-initialise from the best.
    """

    sources: tuple[SourceConfig, ...]
    accel_std: float = math.radians(300.0)
    variance_mode: VarianceMode = VarianceMode.INNOVATION
    variance_lambda: float = 0.05
    gate_sigma: float = 4.0
    max_gap_s: float = 0.1
    max_absent_s: float = 0.0
    frozen_frames: int = 10
    max_rejects: int = 5

    def __post_init__(self) -> None:
        if not self.sources or len({s.name for s in self.sources}) != len(self.sources):
            raise ConfigError('fusion needs at least one source and unique source names')
        if self.accel_std <= 0 or self.gate_sigma <= 0 or self.max_gap_s <= 0:
            raise ConfigError('accel_std, gate_sigma and max_gap_s must be > 0')
        if not 0.0 <= self.max_absent_s <= self.max_gap_s:
            raise ConfigError('max_absent_s must be in [0, max_gap_s]')
        if self.frozen_frames < 0 or self.max_rejects < 1:
            raise ConfigError('frozen_frames must be >= 0 and max_rejects >= 1')


class FusedAngle(NamedTuple):
    """Fused angle at one stamp: value (rad, NaN when invalid), variance (rad^2), valid, used."""

    stamp_s: float
    value: float
    variance: float
    valid: bool
    used: tuple[str, ...]


@dataclass
class _Source:
    config: SourceConfig
    variance: VarianceRecursion
    last_value: float = float('nan')
    last_stamp: float = -math.inf
    repeats: int = 0
    travel: float = 0.0  # rad a relative source has moved since it was last anchored
    counts: dict[str, int] = field(default_factory=lambda: {
        'accepted': 0, 'gated': 0, 'frozen': 0, 'absent': 0, 'rate_gated': 0, 'manoeuvre': 0})


class AngleFusion:
    """Kalman fusion of one angle from named sources, stepped in stamp order."""

    def __init__(self, config: AngleFusionConfig) -> None:
        self.config = config
        self._sources = {s.name: _Source(s, make_variance(
            config.variance_mode, config.variance_lambda, s.initial_variance, s.floor_variance))
            for s in config.sources}
        self._kf = KalmanFilter(dim_x=2, dim_z=1)
        self._kf.H = np.array([[1.0, 0.0]])
        self._initialised = False
        self._t: Optional[float] = None
        self._t_accepted = -math.inf
        self._t_absolute = -math.inf
        self._t_absolute_present = -math.inf
        self._has_absolute = any(not s.relative for s in config.sources)
        self._rejects = 0

    @property
    def counts(self) -> dict[str, dict[str, int]]:
        """Per-source counters (accepted, gated, frozen, absent)."""
        return {n: dict(s.counts) for n, s in self._sources.items()}

    def source_variance(self, name: str) -> float:
        """Current measurement variance (rad^2) of a source, drift growth included."""
        return self._effective_r(self._sources[name], self._t if self._t is not None else 0.0)

    def _effective_r(self, src: _Source, t: float) -> float:
        r = src.variance.variance
        if src.config.relative and math.isfinite(self._t_absolute):
            r += src.config.drift_variance_per_s * max(t - self._t_absolute, 0.0)
        if src.config.relative:
            r += (src.config.scale_std * src.travel) ** 2
        return r

    def _frozen(self, src: _Source, z: float) -> bool:
        """Whether an absolute source repeats a bit-identical value: then it is stuck.

        A relative one is not: a still head on a noise-free image legitimately adds exactly zero
        flow.
        """
        if src.config.relative:
            return False
        src.repeats = src.repeats + 1 if z == src.last_value else 0
        src.last_value = z
        return 0 < self.config.frozen_frames <= src.repeats

    def _anchor_travel(self, present: Mapping[str, float], stamp_s: float) -> None:
        """A relative source within one std of an absolute one is anchored there.

        Its error is now that source's, and its gain error counts from here (vision snaps, resets
        and blends the flow onto beta_p; a flow that agrees by itself is as good).
        """
        anchors = [(z, self._effective_r(self._sources[n], stamp_s)) for n, z in present.items()
                   if not self._sources[n].config.relative]
        for name, z in present.items():
            src = self._sources[name]
            if src.config.relative and any((z - a) ** 2 <= r for a, r in anchors):
                src.travel = 0.0

    def _rate_update(self, src: _Source, stamp_s: float, z: float) -> None:
        """The relative source's step since its previous value measures the rate (H = [0 1])."""
        dt = stamp_s - src.last_stamp
        prev = src.last_value
        src.last_value, src.last_stamp = z, stamp_s
        if not (src.config.relative and 0.0 < dt <= src.config.max_step_gap_s
                and math.isfinite(prev)):
            return
        rate = (z - prev) / dt
        # the step's own noise and the gain error on it (both rad per step)
        r = (src.config.step_std ** 2 + (src.config.scale_std * (z - prev)) ** 2) / dt ** 2
        h = np.array([[0.0, 1.0]])
        innovation = rate - float(self._kf.x[1, 0])
        if innovation ** 2 > self.config.gate_sigma ** 2 * (float(self._kf.P[1, 1]) + r):
            src.counts['rate_gated'] += 1  # a re-anchoring jump, not motion
            src.travel = 0.0
            return
        src.travel += abs(z - prev)
        self._kf.update(np.array([[rate]]), R=np.array([[r]]), H=h)

    def step(self, stamp_s: float, measurements: Mapping[str, Optional[float]]) -> FusedAngle:
        """Fuse the measurements (rad; None = absent) taken at ``stamp_s`` (s, non-decreasing)."""
        cfg = self.config
        if self._t is not None and stamp_s < self._t:
            raise ConfigError(f'stamp {stamp_s} is older than the last fused stamp {self._t}')
        present: dict[str, float] = {}
        for name, src in self._sources.items():
            z = measurements.get(name)
            if z is None or not math.isfinite(z):
                src.counts['absent'] += 1
                continue
            if self._frozen(src, z):
                src.counts['frozen'] += 1
                src.last_stamp = stamp_s
                continue
            present[name] = float(z)
            if not src.config.relative:
                self._t_absolute_present = stamp_s
        self._anchor_travel(present, stamp_s)
        if self._initialised and stamp_s - self._t_accepted > cfg.max_gap_s + STAMP_EPS_S:
            self._initialised = False  # the old state is stale: never carry it over a gap
        if not self._initialised:
            self._t = stamp_s
            for name, z in present.items():
                self._sources[name].last_value = z
                self._sources[name].last_stamp = stamp_s
            return self._initialise(stamp_s, present)
        dt = stamp_s - (self._t if self._t is not None else stamp_s)
        self._t = stamp_s
        # x^- = F x, P^- = F P F^T + Q  (constant rate, white acceleration)
        self._kf.F = np.array([[1.0, dt], [0.0, 1.0]])
        # Q = sigma_a^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]] (filterpy's Q_discrete_white_noise,
        # written out: that helper builds it through scipy's block_diag at ~80 us per call)
        q = cfg.accel_std ** 2
        self._kf.predict(Q=q * np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]]))
        for name, z in present.items():
            self._rate_update(self._sources[name], stamp_s, z)
        x_prior, p_prior = float(self._kf.x[0, 0]), float(self._kf.P[0, 0])
        if self._manoeuvre(present, x_prior, p_prior, stamp_s):
            for name in present:
                self._sources[name].counts['manoeuvre'] += 1
            return self._initialise(stamp_s, present)
        used = []
        for name, z in present.items():
            src = self._sources[name]
            innovation = z - x_prior
            src.variance.update(z, innovation, p_prior)  # sigma^2(k) first: a failure counts now
            r = self._effective_r(src, stamp_s)
            if innovation * innovation > cfg.gate_sigma ** 2 * (p_prior + r):
                src.counts['gated'] += 1
                continue
            self._kf.update(np.array([[z]]), R=np.array([[r]]))
            src.counts['accepted'] += 1
            used.append(name)
            if not src.config.relative:
                self._t_absolute = stamp_s
        if used:
            self._t_accepted = stamp_s
            self._rejects = 0
        elif present:
            self._rejects += 1
            if self._rejects >= cfg.max_rejects:
                return self._initialise(stamp_s, present)
        return self._output(stamp_s, tuple(used))

    def _manoeuvre(self, present: Mapping[str, float], x_prior: float, p_prior: float,
                   stamp_s: float) -> bool:
        """Whether the sources agree on a value the constant-rate prediction cannot reach.

        Then the head moved faster than ``accel_std`` allows (or vision re-anchored both on a new
        track), not a source failing: gated, those innovations would inflate every source's
        variance, and the inflated variances would let the state crawl to the agreed value over
        seconds (measured: a 15 deg step still 9 deg short after 1.7 s), steering the chair on a
        pose the head left long ago. A single source, or sources that disagree, are judged by
        the gate and the variance recursion as before.
        """
        if len(present) < 2 or all(self._sources[n].config.relative for n in present):
            return False
        gate2 = self.config.gate_sigma ** 2
        r = {n: self._effective_r(self._sources[n], stamp_s) for n in present}
        innovations = {n: z - x_prior for n, z in present.items()}
        if any(v * v <= gate2 * (p_prior + r[n]) for n, v in innovations.items()):
            return False
        if len({math.copysign(1.0, v) for v in innovations.values()}) > 1:
            return False
        names = list(present)
        return all((present[a] - present[b]) ** 2 <= gate2 * (r[a] + r[b])
                   for i, a in enumerate(names) for b in names[i + 1:])

    def _initialise(self, stamp_s: float, present: Mapping[str, float]) -> FusedAngle:
        """Restart at rest from the best absolute source (kept rates overshot quick turns)."""
        if not present:
            return FusedAngle(stamp_s, float('nan'), float('inf'), False, ())
        # An absolute source when there is one: started from the flow's accumulated value the
        # state has no anchor and the output stays invalid while beta_p is right there.
        absolute = [n for n in present if not self._sources[n].config.relative] or list(present)
        name = min(absolute, key=lambda n: self._effective_r(self._sources[n], stamp_s))
        src = self._sources[name]
        for other in self._sources.values():
            other.travel = 0.0
        self._kf.x = np.array([[present[name]], [0.0]])
        self._kf.P = np.diag([self._effective_r(src, stamp_s), math.radians(30.0) ** 2])
        self._initialised = True
        self._t_accepted = stamp_s
        self._rejects = 0
        if not src.config.relative:
            self._t_absolute = stamp_s
        src.counts['accepted'] += 1
        return self._output(stamp_s, (name,))

    def _output(self, stamp_s: float, used: tuple[str, ...]) -> FusedAngle:
        if self._has_absolute and (
                stamp_s - self._t_absolute > self.config.max_gap_s + STAMP_EPS_S
                or stamp_s - self._t_absolute_present > self.config.max_absent_s + STAMP_EPS_S):
            # No absolute anchor within the horizon: the state is a guess, so say invalid (the
            # filter keeps it, and the next absolute measurement corrects it).
            return FusedAngle(stamp_s, float('nan'), float('inf'), False, used)
        return FusedAngle(stamp_s, float(self._kf.x[0, 0]), float(self._kf.P[0, 0]), True, used)
