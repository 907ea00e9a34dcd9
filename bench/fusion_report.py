#!/usr/bin/env python3
"""Tables and figures of docs/flow-fusion.md from rendered ground truth (320x240), in-process.

Run by hand: ``.venv/bin/python bench/fusion_report.py [--out docs/img]``. Prints markdown tables:
variance recursions under a failing source, turn vs slide, beta_f drift, conditioning; and writes
the figures like the paper's Figs. 17/22/27 (beta_p, beta_f and fused beta over time) and the
alpha figure of the driving script. Every number comes from headchair_vision.core.flow_eval.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
from typing import Callable, Optional

import numpy as np

from headchair_fusion.core import HeadFusionConfig, HeadSample, VarianceMode
from headchair_vision.core import FrameProcessor, RenderConfig
from headchair_vision.core.flow_eval import (RenderedRun, dim_light, fuse_run, hide_eyes,
                                             run_rendered)
from headchair_vision.core.flow_field import (condition_number, motion_field_matrix,
                                              pivot_from_face, pivot_map)
from headchair_vision.core.flow_pose import AxisAnchor
from headchair_vision.core.flow_processor import FlowProcessorConfig
from headchair_vision.core.render import Pose, render_frame
from headchair_vision.core.sequences import (Keyframe, driving_script, sample, static_test,
                                             sweep)

CFG = RenderConfig()
W0, W1 = 3.0, 4.0   # the failure second
FAIL_SCRIPT = [Keyframe(0, 0, 1.0, ramp_s=0), Keyframe(15, 0, 0.5, ramp_s=1.0),
               Keyframe(-15, 0, 0.5, ramp_s=2.0), Keyframe(10, 0, 0.5, ramp_s=1.5),
               Keyframe(0, 0, 1.0)]
MODES = {'paper (lambda 0.01)': HeadFusionConfig().with_mode(VarianceMode.PAPER, 0.01),
         'innovation (lambda 0.05, default)': HeadFusionConfig()}


def _deg(x: np.ndarray) -> np.ndarray:
    return np.degrees(x)


def _frozen(run: RenderedRun) -> Callable[[int, HeadSample], HeadSample]:
    """beta_p stuck at its value at the start of the window (a hung upstream)."""
    i0 = int(np.searchsorted(run.t, W0))
    held = run.homography[i0]

    def alter(i: int, h: HeadSample) -> HeadSample:
        return h._replace(beta=held.beta, beta_valid=True) if W0 <= run.t[i] < W1 else h
    return alter


def _wild(run: RenderedRun) -> Callable[[int, HeadSample], HeadSample]:
    """beta_p with 6 deg noise (wrong eye matches under a lighting change)."""
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, math.radians(6.0), len(run.t))

    def alter(i: int, h: HeadSample) -> HeadSample:
        if W0 <= run.t[i] < W1 and h.beta_valid:
            return h._replace(beta=h.beta + noise[i])
        return h
    return alter


def failure_table() -> None:
    print('\n### Variance recursions with a failing source (rendered, 1 s failure at 3-4 s)\n')
    print('| failure | recursion | beta MAE deg | beta max deg | max in failure s |')
    print('| --- | --- | --- | --- | --- |')
    poses = sample(FAIL_SCRIPT)
    base = run_rendered(CFG, poses)
    cases: list[tuple[str, RenderedRun, Optional[Callable]]] = [
        ('none', base, None),
        ('eyes occluded', run_rendered(CFG, poses, hide_eyes(CFG, W0, W1)), None),
        ('lighting drop to 5 %', run_rendered(CFG, poses, dim_light(W0, W1, 0.05)), None),
        ('beta_p frozen (frozen check off)', base, _frozen(base)),
        ('beta_p 6 deg noise', base, _wild(base))]
    for name, run, alter in cases:
        for mode, cfg in MODES.items():
            if 'frozen' in name:
                cfg = dataclasses.replace(cfg, beta=dataclasses.replace(cfg.beta, frozen_frames=0))
            beta, _ = fuse_run(run, cfg, alter)
            ok = run.face_visible & np.isfinite(beta)
            err = np.abs(_deg(beta - run.truth_beta))
            win = ok & (run.t >= W0) & (run.t < W1)
            print(f'| {name} | {mode} | {err[ok].mean():.2f} | {err[ok].max():.2f} | '
                  f'{err[win].max():.2f} |')


def static_figure(out: pathlib.Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    run = run_rendered(CFG, sample(static_test(hold_s=1.5)))
    bp, bf = run.column('homography', 'beta'), run.column('flow', 'beta')
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, (y, label) in zip(axes, ((bp, 'beta_p (homography)'), (bf, 'beta_f (optical flow)'),
                                     (run.fused_beta, 'beta (decentralized Kalman fusion)'))):
        ax.plot(run.t, _deg(run.truth_beta), 'k--', lw=1, label='ground truth')
        ax.plot(run.t, _deg(y), lw=1.2, label=label)
        err = np.abs(_deg(y - run.truth_beta))[np.isfinite(y)]
        ax.set_ylabel('deg')
        ax.set_title(f'{label}: MAE {err.mean():.2f} deg, max {err.max():.2f} deg', fontsize=9)
        ax.legend(loc='upper right', fontsize=8)
    axes[-1].set_xlabel('time (s)')
    fig.tight_layout()
    fig.savefig(out / 'fusion_static.png', dpi=90)
    plt.close(fig)
    run = run_rendered(CFG, sample(FAIL_SCRIPT), hide_eyes(CFG, W0, W1))
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.axvspan(W0, W1, color='0.85', label='eyes occluded')
    ax.plot(run.t, _deg(run.truth_beta), 'k--', lw=1, label='ground truth')
    ax.plot(run.t, _deg(run.column('homography', 'beta')), lw=1, label='beta_p')
    ax.plot(run.t, _deg(run.column('flow', 'beta')), lw=1, label='beta_f')
    ax.plot(run.t, _deg(run.fused_beta), lw=1.5, label='fused beta')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('deg')
    ax.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    fig.savefig(out / 'fusion_occlusion.png', dpi=90)
    plt.close(fig)
    run = run_rendered(CFG, sample(driving_script()))
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for ax, angle, truth, fused in ((axes[0], 'beta', run.truth_beta, run.fused_beta),
                                    (axes[1], 'alpha', run.truth_alpha, run.fused_alpha)):
        ax.plot(run.t, _deg(truth), 'k--', lw=1, label='ground truth')
        ax.plot(run.t, _deg(run.column('homography', angle)), lw=1, label=f'{angle} eye fit')
        ax.plot(run.t, _deg(run.column('flow', angle)), lw=1, label=f'{angle}_f')
        ax.plot(run.t, _deg(fused), lw=1.5, label=f'fused {angle}')
        ax.set_ylabel('deg')
        ax.legend(fontsize=8, ncol=4)
    axes[0].set_title('driving script (lighting 0.7 from 7.5 s, face out of frame 12.6-13.2 s)',
                      fontsize=9)
    axes[1].set_xlabel('time (s)')
    fig.tight_layout()
    fig.savefig(out / 'fusion_driving.png', dpi=90)
    plt.close(fig)


def _unanchored() -> FlowProcessorConfig:
    off = AxisAnchor(zero_band_rad=0.0, gain=0.0, gate_rad=math.inf)
    return dataclasses.replace(FlowProcessorConfig(), yaw_anchor=off, pitch_anchor=off)


def turn_slide_table() -> None:
    print('\n### Turn vs pure slide (rendered; beta_f without re-anchoring)\n')
    print('| motion | truth yaw deg | beta_p deg | beta_f deg | fused deg |')
    print('| --- | --- | --- | --- | --- |')
    turn = [Keyframe(0, 0, 1.0, ramp_s=0), Keyframe(10, 0, 1.0, ramp_s=1.0)]
    run = run_rendered(CFG, sample(turn), flow=_unanchored())
    print(f'| turn 0 -> 10 deg | 10.00 | {_deg(run.column("homography", "beta")[-1]):.2f} | '
          f'{_deg(run.column("flow", "beta")[-1]):.2f} | {_deg(run.fused_beta[-1]):.2f} |')
    poses = sample([Keyframe(0, 0, 2.0, ramp_s=0)])
    slid = []
    for fp in poses:
        s = max(0.0, min(1.0, (fp.t - 1.0) / 1.0)) * 10.0
        slid.append(dataclasses.replace(fp, pose=dataclasses.replace(fp.pose, shift_mm=(s, 0.0))))
    run = run_rendered(CFG, slid, flow=_unanchored())
    print(f'| slide 10 mm sideways | 0.00 | {_deg(run.column("homography", "beta")[-1]):.2f} | '
          f'{_deg(run.column("flow", "beta")[-1]):.2f} | {_deg(run.fused_beta[-1]):.2f} |')


def drift_table() -> None:
    print('\n### beta_f drift over 60 s of +-15 deg sweeps (rendered)\n')
    print('| beta_f | error at 60 s deg | max error, last 10 s deg |')
    print('| --- | --- | --- |')
    poses = sample(sweep(15.0, period_s=3.0, cycles=20))
    for name, flow in (('no re-anchoring', _unanchored()), ('re-anchored (default)', None)):
        run = run_rendered(CFG, poses, flow=flow)
        err = np.abs(_deg(run.column('flow', 'beta') - run.truth_beta))
        tail = run.t >= run.t[-1] - 10.0
        print(f'| {name} | {err[-1]:.2f} | {np.nanmax(err[tail]):.2f} |')


def conditioning_table() -> None:
    print('\n### Conditioning of Eq. 26 on the flow points of a rendered frame\n')
    frames = FrameProcessor()
    k = CFG.camera_matrix
    for i in range(20):
        res = frames.process(render_frame(CFG, Pose(), i), i / 30.0, k)
    pts = res.corners - k[:2, 2]
    a = motion_field_matrix(pts[:, 0], pts[:, 1], CFG.focal_px)
    mid = 0.5 * (res.right_eye + res.left_eye) - k[:2, 2]
    pivot = pivot_from_face(mid, 600.0, CFG.focal_px, 100.0)
    print('| model | unknowns | condition number (columns scaled) | points | spread px |')
    print('| --- | --- | --- | --- | --- |')
    spread = f'{np.ptp(pts[:, 0]):.0f} x {np.ptp(pts[:, 1]):.0f}'
    print(f'| free Eq. 27 | 6 | {condition_number(a):.0f} | {len(pts)} | {spread} |')
    cond = condition_number(a @ pivot_map(pivot, 600.0))
    print(f'| pivot 100 mm behind the eyes | 3 | {cond:.2f}'
          f' | {len(pts)} | {spread} |')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', type=pathlib.Path, default=pathlib.Path('docs/img'))
    ap.add_argument('--skip-drift', action='store_true', help='skip the 60 s drift runs')
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    conditioning_table()
    turn_slide_table()
    failure_table()
    if not args.skip_drift:
        drift_table()
    static_figure(args.out)
    print(f'\nfigures written to {args.out}/fusion_static.png, fusion_occlusion.png, '
          'fusion_driving.png')


if __name__ == '__main__':
    main()
