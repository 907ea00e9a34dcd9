"""What a probe saw, turned into the drive pattern, per-hop latencies and frames lost of a run."""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

FPS = 30.0


def holds() -> List[Tuple[float, float, object]]:
    """(hold start, hold end, keyframe) of every driving_script segment, s from the first frame."""
    from headchair_vision.core.sequences import driving_script
    out, t = [], 0.0
    for key in driving_script():
        out.append((t + key.ramp_s, t + key.ramp_s + key.hold_s, key))
        t += key.ramp_s + key.hold_s
    return out


def script_frames() -> int:
    """Frames of the rendered driving sequence at 30 fps."""
    return int(round(holds()[-1][1] * FPS))


def _rows(probe: Dict[str, List[list]], topic: str) -> np.ndarray:
    rows = [r[:4] for r in probe.get(topic, []) if isinstance(r[2], (int, float))]
    return np.array(rows, dtype=float).reshape(-1, 4)


def drive_pattern(probe: Dict[str, List[list]]) -> Dict[str, float]:
    """When the chair first went forward, turned left, went straight, turned right, and stopped.

    Judged on /odom in the order the script drives (forward, left, straight, right, face loss,
    pitch back), not on script times: on a loaded machine the rendered camera falls behind 30 fps
    and its stamps stretch, but the order and the stop stay. Times are s from the first odom.
    """
    odom = _rows(probe, 'odom')
    status = [r for r in probe.get('status', []) if r[2] == 3]
    out = {'odom_messages': float(len(odom))}
    if len(odom) < 50:
        return out
    t, u, w = odom[:, 0] - odom[0, 0], odom[:, 2], odom[:, 3]

    def first(mask: np.ndarray, after: float) -> float:
        idx = np.flatnonzero(mask & (t > after))
        return float(t[idx[0]]) if len(idx) else float('nan')

    active = (status[0][0] - odom[0, 0]) if status else float('nan')
    fwd = first(u > 0.05, 0.0)
    left = first((w > 0.15) & (u > 0.02), fwd)
    right = first((w < -0.15) & (u > 0.02), left)
    straight = first((np.abs(w) < 0.05) & (u > 0.05), left)
    end = t > t[-1] - 1.0
    out.update(active_s=active, forward_s=fwd, left_s=left, straight_s=straight, right_s=right,
               u_max_before_active=float(np.max(np.abs(u[t < active]), initial=0.0))
               if np.isfinite(active) else float('nan'),
               u_end_max=float(np.max(np.abs(u[end]))), w_end_max=float(np.max(np.abs(w[end]))))
    return out


def pattern_ok(p: Dict[str, float]) -> Optional[str]:
    """None if the run drove forward, left, straight, right and stopped, in order; else what not."""
    nan = float('nan')
    checks = [('never enabled', np.isfinite(p.get('active_s', nan))),
              ('moved before the gate was ACTIVE', p.get('u_max_before_active', 1.0) < 1e-3),
              ('did not go forward', np.isfinite(p.get('forward_s', nan))),
              ('did not turn left after going forward', np.isfinite(p.get('left_s', nan))),
              ('did not turn right after the left turn', np.isfinite(p.get('right_s', nan))),
              ('did not go straight between the turns',
               p.get('left_s', nan) < p.get('straight_s', nan) < p.get('right_s', nan)),
              ('did not stop at the end',
               p.get('u_end_max', 1.0) < 0.01 and p.get('w_end_max', 1.0) < 0.02)]
    bad = [name for name, ok in checks if not ok]
    return f"{', '.join(bad)}: {p}" if bad else None


def _percentiles(x: np.ndarray) -> Tuple[float, float, int]:
    if len(x) == 0:
        return float('nan'), float('nan'), 0
    return float(np.percentile(x, 50)), float(np.percentile(x, 99)), len(x)


def hops(probe: Dict[str, List[list]],
         stages: Sequence[str] = ('homography', 'head', 'cmd_stamped')) -> Dict[str, tuple]:
    """Per-hop latency (p50, p99, n) in ms, matched by camera stamp, all on one machine clock.

    The first hop runs from the camera frame's stamp to ``stages[0]`` received on the chair
    computer (it crosses the link, and includes vision when vision runs with the camera); each
    later hop from one stage to the next, and the last row camera -> command in total.
    """
    def first_recv(topic: str) -> Dict[float, float]:
        out: Dict[float, float] = {}
        for recv, stamp, *_ in probe.get(topic, []):
            if isinstance(stamp, (int, float)) and stamp > 0:
                out.setdefault(round(stamp, 6), recv)
        return out

    recv = [first_recv(s) for s in stages]

    def ms(values: list) -> Tuple[float, float, int]:
        return _percentiles(np.array(values) * 1e3)

    out = {f'camera -> {stages[0]}': ms([recv[0][s] - s for s in recv[0]])}
    for (na, ra), (nb, rb) in zip(zip(stages, recv), zip(stages[1:], recv[1:])):
        out[f'{na} -> {nb}'] = ms([rb[s] - ra[s] for s in rb if s in ra])
    out['camera -> command (total)'] = ms([recv[-1][s] - s for s in recv[-1]])
    return out


def frames_lost(probe: Dict[str, List[list]], topic: str = 'homography') -> int:
    """Frames of the sequence that never reached ``topic`` on the chair computer."""
    stamps = {round(r[1], 6) for r in probe.get(topic, []) if isinstance(r[1], (int, float))}
    return max(0, script_frames() - len(stamps))
