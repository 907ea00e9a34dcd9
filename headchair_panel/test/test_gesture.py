"""The eye-closure gesture, measured on the features the real vision pipeline produces from renders.

Deliberate gestures: the ``eye_gestures`` sequence (8 gestures, at neutral and at driving poses,
light 0.7-1.2, closures 1.8-2.5 s), clean and with sensor noise plus JPEG. Not gestures: every
driving and sweep sequence, the static test, lighting steps, face loss and closed eyes while
turning, clean and noisy. The detector is fed exactly as gesture_node feeds it.
"""
from __future__ import annotations

import math

import pytest

from headchair_panel.core.gesture import EyeClosureGesture, GestureParams, GesturePhase
from headchair_panel.gesture_eval import measure

NOISY = dict(noise_sigma=5.0, jpeg_quality=60)
GESTURES = [('eye_gestures', {}), ('eye_gestures', NOISY)]
NOT_GESTURES = [('driving', {}), ('driving', NOISY), ('sweep', {}), ('sweep', NOISY),
                ('sweep_pitch', {}), ('static', {}), ('lighting', NOISY), ('face_loss', {}),
                ('closed_eyes', {})]
NEUTRAL_DEG = 6.0


@pytest.fixture(scope='module')
def outcomes():
    """Every sequence measured once (rendering and vision are the slow part)."""
    return {(name, tuple(sorted(kw.items()))): measure(name, **kw)
            for name, kw in GESTURES + NOT_GESTURES}


def test_deliberate_gestures_are_detected(outcomes) -> None:
    """≥ 95 % of the deliberate gestures complete, within 0.1 s of the 1.5 s hold."""
    made, found, delays = 0, 0, []
    for name, kw in GESTURES:
        out = outcomes[(name, tuple(sorted(kw.items())))]
        assert len(out.gestures) == 8, name
        for (start, _end, _y, _p), hit in zip(out.gestures, out.detected):
            made += 1
            if hit is not None:
                found += 1
                delays.append(hit.t - start)
        assert not out.false, f'{name} {kw}: completions outside a gesture: {out.false}'
    assert found >= 0.95 * made, f'{found} of {made} gestures detected'
    assert all(1.5 <= d <= 1.6 for d in delays), delays


def test_only_gestures_at_neutral_may_arm(outcomes) -> None:
    """The completion says 'neutral' exactly for the gestures made with the head near neutral."""
    for name, kw in GESTURES:
        out = outcomes[(name, tuple(sorted(kw.items())))]
        for (_s, _e, yaw, pitch), hit in zip(out.gestures, out.detected):
            if hit is not None:
                assert hit.neutral == (max(abs(yaw), abs(pitch)) < NEUTRAL_DEG), (yaw, pitch)


def test_driving_never_arms_or_disarms(outcomes) -> None:
    """Zero completions over every driving and sweep sequence (clean and noisy)."""
    seconds = 0.0
    for name, kw in NOT_GESTURES:
        out = outcomes[(name, tuple(sorted(kw.items())))]
        assert not out.gestures, f'{name}: a scripted closure with a still head is a gesture'
        assert not out.false, f'{name} {kw}: false gesture at {[c.t for c in out.false]}'
        seconds += out.seconds
    print(f'gesture: 0 false arms/disarms over {seconds / 60:.2f} min of driving and sweeps')
    assert seconds > 60


def _feed(det: EyeClosureGesture, t0: float, t1: float, closed: bool, cx: float = 160.0,
          face: bool = True, pose=(0.0, 0.0)) -> list:
    out, t = [], t0
    while t < t1 - 1e-9:
        if not closed:
            det.on_head(t, pose[0], pose[1], True)
        r = det.on_features(t, face, not closed, cx if face else math.nan, 118.0,
                            118.0 if face else math.nan)
        if r is not None:
            out.append((round(t, 3), r))
        t += 1 / 30
    return out


def test_blinks_moves_and_gaps() -> None:
    """Blinks never count; a turn with closed eyes breaks it; a missed face frame does not."""
    det = EyeClosureGesture()
    assert _feed(det, 0.0, 1.0, False) == []
    assert _feed(det, 1.0, 1.4, True) == []                     # a 0.4 s blink
    assert _feed(det, 1.4, 2.0, False) == []
    assert _feed(det, 2.0, 2.5, True) == [] and not det.showing(2.3) and det.showing(2.5)
    moved = _feed(det, 2.5, 4.0, True, cx=166.0)                 # turned 6 px: > 3 % of 118
    assert moved == [] and 'moved' in det.broken and det.phase is GesturePhase.DONE
    assert _feed(det, 4.0, 4.6, False) == []
    got = _feed(det, 4.6, 5.0, True) + _feed(det, 5.0, 5.1, True, face=False) + \
        _feed(det, 5.1, 6.5, True)
    assert len(got) == 1 and got[0][1] is True and 6.0 <= got[0][0] <= 6.2
    assert _feed(det, 6.5, 8.0, True) == [], 'one closure completes once'
    assert _feed(det, 8.0, 8.6, False) == []
    off = _feed(det, 8.6, 9.0, False, pose=(0.0, math.radians(15.0))) + _feed(det, 9.0, 11.0, True)
    assert len(off) == 1 and off[0][1] is False, 'made pitched forward: disarms, never arms'


def test_parameters_are_checked() -> None:
    """Out-of-range thresholds are refused at start."""
    for bad in (dict(hold_s=0.2), dict(show_after_s=2.0), dict(still_fraction=0.0),
                dict(neutral_tolerance=1.0), dict(far_frames=0)):
        with pytest.raises(ValueError):
            GestureParams(**bad)
