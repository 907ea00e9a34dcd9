"""When each auto-enable step landed in a recorded demo, from its topics alone.

The delay from the first frame with both eyes to the gate's ACTIVE is a responsiveness figure
(docs/calibration.md, "Demo timing"): bench/auto_enable_delay.py measures it over several runs,
and tests/test_run_e2e.py checks what it must achieve, driving before the neutral hold ends.
Both read it here, so they measure the same thing. Times are seconds after that first frame's
camera stamp; a state's time is the stamp of the first status message in that state.
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np

from .series import Experiment

STATE_ACTIVE = 3    # ControlStatus.STATE_ACTIVE

STEPS = ('vision calibrated', 'first valid fused pose', 'control calibrated', 'gate ACTIVE')


def first_both_eyes(exp: Experiment) -> Optional[float]:
    """Camera stamp (s) of the first frame vision measured both eyes in; None if none."""
    feats = exp.get('/headchair/features')
    if not len(feats):
        return None
    eyes = (feats['face_found'] > 0) & (feats['right_eye'] == 1) & (feats['left_eye'] == 1)
    return float(feats['stamp'][eyes][0]) if eyes.any() else None


def _col(series, name: str) -> np.ndarray:
    """A column, empty when the topic was not recorded (an empty series has no columns)."""
    return series.cols.get(name, np.empty(0))


def _first(times: np.ndarray, after: float) -> float:
    later = times[times >= after]
    return float(later[0] - after) if later.size else float('nan')


def auto_enable_steps(exp: Experiment) -> Optional[Dict[str, float]]:
    """STEPS -> s after the first frame with both eyes (NaN: not reached); None without eyes."""
    t0 = first_both_eyes(exp)
    if t0 is None:
        return None
    head = exp.get('/headchair/head')
    status = exp.get('/headchair/control_status')
    valid = (_col(head, 'alpha_valid') > 0) & (_col(head, 'beta_valid') > 0)
    stamps = _col(status, 'stamp')
    return {
        'vision calibrated': _first(exp.get('/headchair/vision/calibration').recv, t0),
        'first valid fused pose': _first(head.recv[valid], t0),
        'control calibrated': _first(stamps[_col(status, 'calibrated') > 0], t0),
        'gate ACTIVE': _first(stamps[_col(status, 'state') == STATE_ACTIVE], t0),
    }
