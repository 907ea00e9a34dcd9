"""Step responses of dynamic_node's control law on the Eq. 29 chair, with and without compensation.

Run by hand: ``.venv/bin/python bench/control_step_response.py [--plot docs/img/control_step.png]``.
Prints the markdown table of docs/control.md (rise time 10-90 %, overshoot, steady-state error)
for u: 0 -> 0.1 m/s and omega: 0 -> 0.4 rad/s, with the controller's theta exact and 30 % off.
"""
from __future__ import annotations

import argparse
from dataclasses import replace

from headchair_control.core import (PAPER_GAINS, PAPER_THETA, CompensationParams, DriveParams,
                                    simulate_step, step_metrics)
from headchair_sim.core import ChairParams, ChairPose, step

U_REF, W_REF, SECONDS = 0.1, 0.4, 8.0


def plant(u, w, u_cmd, w_cmd, dt, params=ChairParams()):
    s = step(ChairPose(u=u, omega=w), u_cmd, w_cmd, dt, params)
    return s.u, s.omega


def cases():
    base = DriveParams()
    yield 'no compensation', replace(base, compensate=False), 1.0
    for label, gains in (('paper gains k_u=0.9, k_w=0.2', PAPER_GAINS),
                         ('default gains k_u=5, k_w=8', (base.compensation.k_u,
                                                         base.compensation.k_omega))):
        for scale in (1.0, 0.7, 1.3):
            theta = tuple(t * scale for t in PAPER_THETA)
            yield label, replace(base, compensation=CompensationParams(theta, *gains)), scale


def fmt(x: float, unit: str) -> str:
    return 'n/a' if x != x else f'{x:.2f}{unit}'


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--plot', help='write a figure of the nominal responses to this PNG')
    args = ap.parse_args()
    print('| controller | theta used / true | u rise | u overshoot | u ss error | '
          'omega rise | omega overshoot | omega ss error |')
    print('|---|---|---|---|---|---|---|---|')
    traces = {}
    for label, params, scale in cases():
        tu = simulate_step(params, plant, U_REF, 0.0, SECONDS)
        tw = simulate_step(params, plant, 0.0, W_REF, SECONDS)
        mu, mw = step_metrics(tu.t, tu.u, U_REF), step_metrics(tw.t, tw.omega, W_REF)
        print(f'| {label} | {scale:.1f} | {fmt(mu.rise_time, " s")} | {fmt(mu.overshoot, " %")} '
              f'| {fmt(mu.steady_state_error, " %")} | {fmt(mw.rise_time, " s")} | '
              f'{fmt(mw.overshoot, " %")} | {fmt(mw.steady_state_error, " %")} |')
        if scale == 1.0:
            traces[label] = (tu, tw)
    if args.plot:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
        for label, (tu, tw) in traces.items():
            a1.plot(tu.t, tu.u, label=label)
            a2.plot(tw.t, tw.omega, label=label)
        a1.axhline(U_REF, color='k', lw=0.6, ls='--')
        a2.axhline(W_REF, color='k', lw=0.6, ls='--')
        a1.set(xlabel='t (s)', ylabel='u (m/s)', title='u step 0 -> 0.1 m/s (theta exact)')
        a2.set(xlabel='t (s)', ylabel='omega (rad/s)', title='omega step 0 -> 0.4 rad/s')
        a2.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f'\nfigure: {args.plot}')


if __name__ == '__main__':
    main()
