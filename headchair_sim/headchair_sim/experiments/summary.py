"""The numbers of an experiment: rate, latency percentiles, time enabled, safety stops.

Latency is measured, not estimated: every message derived from a camera frame carries the
frame's stamp, and the bag records when the message reached the recorder, so each stage's
``recv - stamp`` is capture-to-that-stage latency plus one DDS hop to the recorder (an upper
bound on what the next node sees). Frame-to-command latency uses /headchair/cmd_vel_stamped,
whose stamp is the frame behind the command.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

import numpy as np

from .series import Experiment

__all__ = ['LATENCY_STAGES', 'Latency', 'SafetyStop', 'latency', 'safety_stops',
           'time_in', 'summary_markdown']

# (label, topic) in pipeline order; the stamp of each is the camera-frame stamp.
LATENCY_STAGES: Tuple[Tuple[str, str], ...] = (
    ('frame -> /camera/image_raw', '/camera/image_raw'),
    ('frame -> /headchair/features', '/headchair/features'),
    ('frame -> /headchair/pose/homography', '/headchair/pose/homography'),
    ('frame -> /headchair/pose/flow', '/headchair/pose/flow'),
    ('frame -> /headchair/head (fused)', '/headchair/head'),
    ('frame -> reference (/headchair/cmd_vel_ref_stamped)', '/headchair/cmd_vel_ref_stamped'),
    ('frame -> command (/headchair/cmd_vel_stamped)', '/headchair/cmd_vel_stamped'),
)
# ControlStatus states (headchair_msgs/ControlStatus.msg) that are a safety stop.
_STOP_STATES = {4: 'STOPPING', 5: 'ESTOP'}
_STATE_NAMES = {0: 'UNCALIBRATED', 1: 'DISABLED', 2: 'WAIT_NEUTRAL', 3: 'ACTIVE', 4: 'STOPPING',
                5: 'ESTOP'}


@dataclass(frozen=True)
class Latency:
    """Percentiles (ms) of one stage's latency over ``n`` messages."""

    n: int
    p50: float
    p95: float
    p99: float
    max: float


@dataclass(frozen=True)
class SafetyStop:
    """One entry into a stopping state: when (s from bag start), which state, and why."""

    t: float
    state: str
    reason: str


def latency(recv: np.ndarray, stamp: np.ndarray) -> Latency:
    """Percentiles of ``recv - stamp`` in ms over the first message per stamp.

    First per stamp: the 50 Hz controller repeats the latest frame's stamp until the next frame,
    and the latency that matters is to the first command computed from a frame. Messages
    without a stamp (zero) are ignored.
    """
    ok = np.flatnonzero(stamp > 0)
    _, first = np.unique(stamp[ok], return_index=True)
    ok = ok[first]
    d = (recv[ok] - stamp[ok]) * 1e3
    if d.size == 0:
        nan = float('nan')
        return Latency(0, nan, nan, nan, nan)
    p50, p95, p99 = np.percentile(d, [50, 95, 99])
    return Latency(int(d.size), float(p50), float(p95), float(p99), float(d.max()))


def time_in(recv: np.ndarray, flag: np.ndarray, end: float) -> float:
    """Seconds during which a sampled boolean was true (each sample holds until the next)."""
    if recv.size == 0:
        return 0.0
    spans = np.diff(np.append(recv, max(end, recv[-1])))
    return float(np.sum(spans[flag.astype(bool)]))


def safety_stops(exp: Experiment, topic: str = '/headchair/control_status') -> List[SafetyStop]:
    """Every transition of the safety gate into STOPPING or ESTOP, with its reason."""
    s = exp.get(topic)
    if len(s) == 0:
        return []
    state = s['state'].astype(int)
    prev = np.concatenate(([-1], state[:-1]))
    entries = np.flatnonzero(np.isin(state, list(_STOP_STATES)) & (state != prev))
    return [SafetyStop(float(s.recv[i] - exp.start), _STOP_STATES[state[i]],
                       s.text[i] if i < len(s.text) else '') for i in entries]


def _fmt(x: float, digits: int = 1) -> str:
    return 'n/a' if not np.isfinite(x) else f'{x:.{digits}f}'


def _latency_rows(exp: Experiment) -> List[str]:
    rows = ['| stage | n | p50 (ms) | p95 (ms) | p99 (ms) | max (ms) |',
            '|---|---|---|---|---|---|']
    for label, topic in LATENCY_STAGES:
        s = exp.get(topic)
        if len(s) == 0 or 'stamp' not in s.cols:
            continue
        lat = latency(s.recv, s['stamp'])
        rows.append(f'| {label} | {lat.n} | {_fmt(lat.p50)} | {_fmt(lat.p95)} | '
                    f'{_fmt(lat.p99)} | {_fmt(lat.max)} |')
    return rows


def summary_markdown(exp: Experiment, figures: Sequence[str] = ()) -> str:
    """The report's summary.md text."""
    end = exp.start + exp.duration
    frames = exp.get('/camera/image_raw')
    stamps = frames['stamp'] if len(frames) else np.empty(0)
    fps = (stamps.size - 1) / (stamps[-1] - stamps[0]) if stamps.size > 1 and \
        stamps[-1] > stamps[0] else float('nan')
    status = exp.get('/headchair/control_status')
    enabled = time_in(status.recv, status['enabled'], end) if len(status) else 0.0
    active = time_in(status.recv, status['state'] == 3, end) if len(status) else 0.0
    odom = exp.get('/odom')
    path_len = float(np.sum(np.hypot(np.diff(odom['x']), np.diff(odom['y'])))) \
        if len(odom) > 1 else 0.0
    lines = [f'# Experiment report: {exp.path.name}', '',
             f'- bag: `{exp.path}`',
             f'- duration: {exp.duration:.2f} s',
             f'- frames: {stamps.size} (camera {_fmt(fps)} fps)',
             f'- time enabled: {enabled:.2f} s, of which moving with the head (ACTIVE): '
             f'{active:.2f} s',
             f'- distance driven: {path_len:.2f} m', '']
    lines += ['## Latency', '',
              "From the camera frame's stamp to the message's arrival at the recorder (one DDS "
              'hop after the stage published it).', ''] + _latency_rows(exp) + ['']
    stops = safety_stops(exp)
    lines += ['## Safety stops', '', f'{len(stops)} safety stop(s).', '']
    if stops:
        lines += ['| t (s) | state | reason |', '|---|---|---|']
        lines += [f'| {s.t:.2f} | {s.state} | {s.reason or "(none given)"} |' for s in stops]
        lines.append('')
    problems: Dict[Tuple[int, str, str], int] = {}
    for _, level, name, message in exp.diagnostics:
        if level >= 1:
            key = (level, name, message)
            problems[key] = problems.get(key, 0) + 1
    lines += ['## Diagnostics (WARN and ERROR)', '']
    if problems:
        lines += ['| level | name | message | times |', '|---|---|---|---|']
        lines += [f'| {("OK", "WARN", "ERROR", "STALE")[min(lv, 3)]} | {n} | {m} | {c} |'
                  for (lv, n, m), c in sorted(problems.items(), key=lambda kv: -kv[1])]
    else:
        lines.append('none.')
    lines += ['', '## Messages per topic', '', '| topic | type | messages |', '|---|---|---|']
    for topic in sorted(exp.counts):
        t = exp.topics.get(topic)
        lines.append(f'| {topic} | {t.msgtype if t else ""} | {exp.counts[topic]} |')
    if figures:
        lines += ['', '## Figures', ''] + [f'![{f}]({f})' for f in figures]
    return '\n'.join(lines) + '\n'
