"""The paper's experiment figures (Perez et al., Figs. 17-30) drawn from a recorded Experiment.

Line styles follow the paper: beta from the homography dashed, from optical flow dash-dot,
fused solid. Time is seconds from the first camera frame (the graph's start-up before it is
left of zero); angle curves use the frame stamps
(when the head was in that pose), velocity curves the receive times. Spans where the safety
gate let the head drive (ACTIVE) are shaded, so a flat command can be told from a stopped gate.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Dict, List, Tuple

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .series import Experiment, TopicSeries  # noqa: E402

__all__ = ['FIGURES', 'write_figures']


def _t(exp: Experiment, s: TopicSeries, use_stamp: bool) -> np.ndarray:
    base = s['stamp'] if use_stamp and 'stamp' in s.cols else s.recv
    return base - exp.t0


def _shade_active(ax: plt.Axes, exp: Experiment) -> None:
    s = exp.get('/headchair/control_status')
    if len(s) == 0:
        return
    active = (s['state'] == 3).astype(int)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], active, [0]))))
    t = np.append(s.recv - exp.t0, exp.start + exp.duration - exp.t0)
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[b], color='tab:green', alpha=0.08, lw=0,
                   label='gate ACTIVE' if k == 0 else None)


def _angle(exp: Experiment, ax: plt.Axes, key: str,
           sources: List[Tuple[str, str, str, str]]) -> bool:
    drawn = False
    for topic, label, style, colour in sources:
        s = exp.get(topic)
        if len(s) == 0 or key not in s.cols:
            continue
        y = np.degrees(np.where(s[f'{key}_valid'] > 0, s[key], np.nan))
        ax.plot(_t(exp, s, True), y, style, color=colour, lw=1.2, label=label)
        drawn = True
    ax.set_ylabel(f'{"β" if key == "beta" else "α"} (deg)')
    return drawn


def _beta(exp: Experiment, ax: plt.Axes) -> bool:
    return _angle(exp, ax, 'beta', [
        ('/headchair/pose/homography', 'homography β_p', '--', 'tab:blue'),
        ('/headchair/pose/flow', 'optical flow β_f', '-.', 'tab:orange'),
        ('/headchair/head', 'fused β', '-', 'k')])


def _alpha(exp: Experiment, ax: plt.Axes) -> bool:
    return _angle(exp, ax, 'alpha', [
        ('/headchair/pose/flow', 'optical flow α_f', '-.', 'tab:orange'),
        ('/headchair/head', 'fused α', '-', 'k')])


def _velocity(key: str, unit: str) -> Callable[[Experiment, plt.Axes], bool]:
    def draw(exp: Experiment, ax: plt.Axes) -> bool:
        drawn = False
        for topic, label, style in (('/headchair/cmd_vel_ref', 'reference (kinematic)', '--'),
                                    ('/cmd_vel', 'command (dynamic)', ':'),
                                    ('/odom', 'measured (odometry)', '-')):
            s = exp.get(topic)
            if len(s) and key in s.cols:
                ax.plot(_t(exp, s, False), s[key], style, lw=1.2, label=label)
                drawn = True
        ax.set_ylabel(unit)
        return drawn
    return draw


def _path(exp: Experiment, ax: plt.Axes) -> bool:
    s = exp.get('/odom')
    if len(s) == 0:
        return False
    ax.plot(s['x'], s['y'], '-', color='k', lw=1.5, label='path')
    ax.plot(s['x'][:1], s['y'][:1], 'o', color='tab:green', label='start')
    ax.plot(s['x'][-1:], s['y'][-1:], 's', color='tab:red', label='end')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_aspect('equal', adjustable='datalim')
    return True


# file name -> (title, drawing function, is a time plot)
FIGURES: Dict[str, Tuple[str, Callable[[Experiment, plt.Axes], bool], bool]] = {
    'beta.png': ('Head yaw β: homography, optical flow, fusion (cf. Figs. 17/22/27)', _beta,
                 True),
    'alpha.png': ('Head pitch α (cf. Figs. 18/23)', _alpha, True),
    'linear_velocity.png': ('Linear velocity u (cf. Figs. 19/24/28)', _velocity('u', 'u (m/s)'),
                            True),
    'angular_velocity.png': ('Angular velocity ω (cf. Figs. 20/25/29)',
                             _velocity('w', 'ω (rad/s)'), True),
    'path.png': ('Path of the wheelchair (cf. Figs. 21/26/30)', _path, False),
}


def write_figures(exp: Experiment, out: Path) -> List[str]:
    """Draw every figure the bag has data for into ``out``; return the file names written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (title, draw, timed) in FIGURES.items():
        fig, ax = plt.subplots(figsize=(8, 3.6) if timed else (6, 6), dpi=100)
        try:
            if not draw(exp, ax):
                continue
            if timed:
                _shade_active(ax, exp)
                ax.set_xlabel('t (s) from the first camera frame')
                ax.set_xlim(min(0.0, exp.start - exp.t0),
                            max(exp.start + exp.duration - exp.t0, 1e-3))
            ax.set_title(title, fontsize=10)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc='best')
            fig.tight_layout()
            fig.savefig(out / name)
            written.append(name)
        finally:
            plt.close(fig)
    return written
