"""What a probe saw, turned into the drive pattern and per-hop latencies of a run.

Script times come from headchair_vision's driving_script (as the one-host end-to-end test): a
window opens ``LAG`` s after its segment's hold begins, room for ramps and the chair's response.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

LAG = 0.6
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


def _segment(pred) -> Tuple[float, float]:
    return next((a, b) for a, b, k in holds() if pred(k))


def _rows(probe: Dict[str, List[list]], topic: str) -> np.ndarray:
    rows = [r[:4] for r in probe.get(topic, []) if isinstance(r[2], (int, float))]
    return np.array(rows, dtype=float).reshape(-1, 4)


def _mean(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    sel = (t >= a) & (t <= b)
    return float(np.mean(y[sel])) if sel.sum() >= 5 else float('nan')


def drive_pattern(probe: Dict[str, List[list]],
                  first_stage: str = 'homography') -> Dict[str, float]:
    """Mean u (forward) and ω (left, straight, right) in their segments, and the stop after loss.

    Script time 0 is the first frame: the last frame that reached ``first_stage`` is the script's
    last (camera_node never skips the end of a file input), so t0 = its stamp - (N - 1) / 30.
    """
    stage = _rows(probe, first_stage)
    odom = _rows(probe, 'odom')
    if len(stage) == 0 or len(odom) == 0:
        return {'stage_messages': float(len(stage)), 'odom_messages': float(len(odom))}
    t0 = stage[:, 1].max() - (script_frames() - 1) / FPS
    t, u, w = odom[:, 1] - t0, odom[:, 2], odom[:, 3]
    neutral = _segment(lambda k: True)
    left = _segment(lambda k: k.yaw_deg > 5)
    right = _segment(lambda k: k.yaw_deg < -5)
    straight = next((a, b) for a, b, k in holds() if left[1] <= a < right[0] and k.yaw_deg == 0)
    forward = _segment(lambda k: k.pitch_deg > 5 and k.yaw_deg == 0)
    lost = _segment(lambda k: not k.face_visible)
    after = t > lost[1] + 1.0
    return {
        'stage_messages': float(len(stage)),
        'first_frame_s': float(stage[:, 1].min() - t0),
        'u_before_enable_max': float(np.max(np.abs(u[t < neutral[1]]), initial=0.0)),
        'u_forward': _mean(t, u, forward[0] + LAG, forward[1]),
        'w_left': _mean(t, w, left[0] + LAG, left[1]),
        'w_straight': _mean(t, w, straight[0] + LAG, straight[1]),
        'w_right': _mean(t, w, right[0] + LAG, right[1]),
        'u_end_max': float(np.max(np.abs(u[after]), initial=0.0)) if after.any() else float('nan'),
    }


def pattern_ok(p: Dict[str, float]) -> Optional[str]:
    """None if the run drove forward, left, straight, right and stopped; else what failed."""
    checks = [('moved before calibration', p.get('u_before_enable_max', 1.0) < 1e-3),
              ('did not go forward', p.get('u_forward', 0.0) > 0.05),
              ('did not turn left', p.get('w_left', 0.0) > 0.1),
              ('did not turn right', p.get('w_right', 0.0) < -0.1),
              ('did not go straight between the turns',
               abs(p.get('w_straight', 1.0)) < 0.3 * abs(p.get('w_left', 0.0))),
              ('did not stop at the end', p.get('u_end_max', 1.0) < 0.01)]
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
