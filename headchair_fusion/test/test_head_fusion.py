"""Stamp pairing and head fusion: stamp order, out-of-order and NaN rejection, alpha, expiry."""
from __future__ import annotations

import math

import pytest

from headchair_fusion.core import FLOW, HOMOGRAPHY, ConfigError, HeadFusion, HeadSample, StampPairer

NAN = float('nan')


def _s(t, beta, alpha=NAN, valid=True, alpha_valid=False, gamma=NAN):
    return HeadSample(t, alpha, beta, gamma, 1e-4, 1e-4, 1e-4, alpha_valid, valid,
                      not math.isnan(gamma))


def test_pairer_waits_for_both_sources_and_releases_in_stamp_order():
    """Frames leave when complete, oldest first, even if the sources arrive crossed."""
    p = StampPairer((HOMOGRAPHY, FLOW), window_s=0.1)
    assert p.add(FLOW, 1.00, 'f1') == []
    assert p.add(FLOW, 1.03, 'f2') == []
    assert p.add(HOMOGRAPHY, 1.00, 'h1') == [(1.00, {FLOW: 'f1', HOMOGRAPHY: 'h1'})]
    assert p.add(HOMOGRAPHY, 1.03, 'h2') == [(1.03, {FLOW: 'f2', HOMOGRAPHY: 'h2'})]


def test_pairer_rejects_out_of_order_and_times_out_a_silent_source():
    """A stamp older than a released frame is counted; a missing source delays at most window_s."""
    p = StampPairer((HOMOGRAPHY, FLOW), window_s=0.1)
    p.add(HOMOGRAPHY, 1.0, 'h')
    p.add(FLOW, 1.0, 'f')
    assert p.add(FLOW, 0.9, 'old') == []
    assert p.add(FLOW, 1.0, 'dup') == []
    assert p.out_of_order == 2
    assert p.add(HOMOGRAPHY, 1.05, 'h') == []
    out = p.add(HOMOGRAPHY, 1.2, 'h')
    assert [t for t, _ in out] == [1.05]
    assert p.flush() == [(1.2, {HOMOGRAPHY: 'h'})]
    with pytest.raises(ConfigError, match='unknown source'):
        p.add('imu', 2.0, 'x')


def test_a_source_back_from_silence_is_paired_again_even_when_it_arrives_second():
    """Both sources quiet for 2 s (vision_node frozen), then each frame's flow after its homography.

    The first frame after the silence leaves on the homography alone (the flow was not live) and
    its flow is rejected as late; from the next frame on, both are paired again.
    """
    p = StampPairer((HOMOGRAPHY, FLOW), window_s=0.1, source_timeout_s=0.5)
    for t in (1.0, 1.033):
        p.add(HOMOGRAPHY, t, 'h')
        p.add(FLOW, t, 'f')
    released = []
    for i in range(10):
        t = 3.0 + i / 30.0
        released += p.add(HOMOGRAPHY, t, 'h')
        released += p.add(FLOW, t, 'f')
    assert released[0] == (3.0, {HOMOGRAPHY: 'h'}) and p.out_of_order == 1
    assert [set(frame) for _, frame in released[1:]] == [{HOMOGRAPHY, FLOW}] * 9


def test_head_fusion_fuses_by_stamp_not_arrival():
    """Late flow for an earlier frame is fused with that frame's homography, in stamp order."""
    fus = HeadFusion()
    out = []
    out += fus.add(HOMOGRAPHY, _s(0.000, 0.10))
    out += fus.add(HOMOGRAPHY, _s(0.033, 0.11))
    out += fus.add(FLOW, _s(0.000, 0.10))
    out += fus.add(FLOW, _s(0.033, 0.11))
    assert [o.stamp_s for o in out] == [0.000, 0.033]
    assert out[-1].beta.used == (HOMOGRAPHY, FLOW)
    assert out[-1].beta.value == pytest.approx(0.11, abs=0.005)


def test_nan_and_out_of_order_inputs_are_counted_not_fused():
    """A 'valid' NaN and a stale stamp are dropped with counts; fusion carries on."""
    fus = HeadFusion()
    fus.add(HOMOGRAPHY, _s(1.0, 0.0))
    fus.add(FLOW, _s(1.0, 0.0))
    assert fus.add(HOMOGRAPHY, _s(1.1, NAN)) == []
    assert fus.add(FLOW, _s(0.5, 0.0)) == []
    assert (fus.nan_rejected, fus.out_of_order) == (1, 1)
    out = fus.add(FLOW, _s(1.1, 0.01)) + fus.add(HOMOGRAPHY, _s(1.13, 0.012))
    assert all(o.beta.valid for o in out)


def test_invalid_flags_mean_absent_and_long_silence_is_invalid():
    """valid=False values are absent (not zero).

    A frame without any usable source is invalid at once, never extrapolated.
    """
    fus = HeadFusion()
    fus.add(HOMOGRAPHY, _s(0.0, 0.2))
    fus.add(FLOW, _s(0.0, 0.2))
    t = 0.0
    outs = []
    for _ in range(9):
        t += 1 / 30
        outs += fus.add(HOMOGRAPHY, _s(t, 0.0, valid=False))
        outs += fus.add(FLOW, _s(t, 0.0, valid=False))
    assert all(not o.beta.valid and math.isnan(o.beta.value) for o in outs)
    gone = HeadFusion.invalid(t + 0.3)
    assert not (gone.beta.valid or gone.alpha.valid or gone.gamma_valid)


def test_alpha_is_fused_from_absolute_and_flow_pitch_and_gamma_passed():
    """Alpha uses the homography's absolute pitch when valid, else alpha_f; gamma is the flow's."""
    fus = HeadFusion()
    fus.add(HOMOGRAPHY, _s(0.0, 0.0, alpha=0.10, alpha_valid=True))
    out = fus.add(FLOW, _s(0.0, 0.0, alpha=0.10, alpha_valid=True, gamma=0.02))
    assert out[0].alpha.valid and out[0].alpha.value == pytest.approx(0.10)
    assert out[0].gamma_valid and out[0].gamma == 0.02
    fus.add(HOMOGRAPHY, _s(1 / 30, 0.0))
    out = fus.add(FLOW, _s(1 / 30, 0.0, alpha=0.101, alpha_valid=True))
    assert out[0].alpha.used == (FLOW,)
