"""Decentralized Kalman fusion of one angle: weighting, failures, missing data, validity."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from headchair_fusion.core import (
    AngleFusion, AngleFusionConfig, ConfigError, SourceConfig, VarianceMode)

DEG = math.pi / 180.0


def _cfg(mode=VarianceMode.INNOVATION, lam=0.05, **kw):
    """Both sources; the flow fits the simulated one (0.03 deg steps, exact gain: conftest)."""
    flow = SourceConfig('f', relative=True, step_std=0.1 * DEG, scale_std=0.0)
    return AngleFusionConfig(sources=(SourceConfig('p'), flow),
                             variance_mode=mode, variance_lambda=lam, **kw)


def _run(sim, cfg, failure, fail=(120, 150)):
    t, truth, bp, bf = sim(failure, fail=fail)
    fus = AngleFusion(cfg)
    out = [fus.step(t[k], {'p': None if math.isnan(bp[k]) else bp[k], 'f': bf[k]})
           for k in range(len(t))]
    err = np.degrees(np.abs(np.array([o.value for o in out]) - truth))
    return out, err, fus


@pytest.mark.parametrize('failure', ['none', 'eyes_lost', 'lighting', 'frozen'])
def test_innovation_fusion_survives_a_failing_source(sim, failure):
    """Over a 1 s failure of beta_p every valid output is within 1.5 deg (MAE <= 0.4 deg).

    A beta_p that is absent makes the output invalid from its first missing frame (beta_f alone
    drifts: it may not steer), a noisy or stuck one is outvoted and the output stays valid.
    """
    cfg = _cfg(frozen_frames=0)  # frozen handled by the recursion alone here
    out, err, _ = _run(sim, cfg, failure)
    valid = np.array([o.valid for o in out])
    assert err[valid].max() <= 1.5
    assert err[valid].mean() <= 0.4
    if failure == 'eyes_lost':
        assert not valid[120:150].any() and valid[150:].all()
    else:
        assert valid.mean() >= 0.97


@pytest.mark.parametrize('failure', ['none', 'eyes_lost', 'lighting', 'frozen'])
def test_paper_recursion_is_worse_than_innovation(sim, failure):
    """The paper's second-moment variance weighs the sources by |beta|, not by their errors.

    Its mean error is > 2x the innovation recursion's, with or without a failing source.
    """
    _, err_paper, _ = _run(sim, _cfg(VarianceMode.PAPER, 0.01, frozen_frames=0), failure)
    _, err_innov, _ = _run(sim, _cfg(frozen_frames=0), failure)
    assert np.nanmean(err_paper) > 2.0 * np.nanmean(err_innov)  # invalid outputs are NaN
    assert np.nanmean(err_innov) < 0.2


def test_fused_is_better_than_either_source_when_both_work(sim):
    """Both sources healthy: the fused error is below beta_p's own (0.5 deg noise)."""
    t, truth, bp, _ = sim('none')
    _, err, _ = _run(sim, _cfg(), 'none')
    assert err.mean() < 0.8 * np.degrees(np.abs(bp - truth)).mean()


def test_beta_p_absent_follows_beta_f_only_within_max_absent_s(sim):
    """With max_absent_s = 0.1 s beta_f alone is followed for 0.1 s, then invalid.

    Its variance grows frame by frame, for the frames within 0.1 s of the last beta_p, and is
    invalid after.
    """
    out, _, _ = _run(sim, _cfg(max_absent_s=0.1), 'eyes_lost')
    bridged = out[120:123]                      # 1, 2 and 3 frames (<= 0.1 s) after the last
    assert all(o.valid and o.used == ('f',) for o in bridged)
    assert bridged[-1].variance > bridged[0].variance
    assert not any(o.valid for o in out[124:150])


def test_both_absent_longer_than_gap_is_invalid_then_recovers():
    """No source for > 0.2 s (bridging allowed that long).

    Invalid (NaN), never held; the next measurement restarts.
    """
    fus = AngleFusion(_cfg(max_gap_s=0.2, max_absent_s=0.2))
    for k in range(10):
        assert fus.step(k / 30, {'p': 0.1, 'f': 0.1 + 1e-4 * k}).valid
    outs = [fus.step((10 + k) / 30, {'p': None, 'f': None}) for k in range(10)]
    gap = [(k + 1) / 30 for k in range(10)]
    for o, g in zip(outs, gap):
        assert o.valid == (g <= 0.2 + 1e-9)
        assert o.valid or math.isnan(o.value)
    again = fus.step(21 / 30, {'p': 0.3, 'f': None})
    assert again.valid and again.value == pytest.approx(0.3)


def test_default_bridges_no_frame_without_an_absolute_source():
    """Defaults: the first frame without beta_p is invalid, whatever beta_f says."""
    fus = AngleFusion(_cfg())
    for k in range(10):
        assert fus.step(k / 30, {'p': 0.1 + 1e-4 * k, 'f': 0.1 + 1e-4 * k}).valid
    assert not fus.step(10 / 30, {'p': None, 'f': 0.101}).valid
    assert not fus.step(11 / 30, {'p': None, 'f': None}).valid
    assert fus.step(12 / 30, {'p': 0.1012, 'f': 0.1012}).valid


def test_one_outlier_at_10_fps_is_bridged():
    """Frames 0.1 s apart (10 fps), max_gap_s 0.1: a gated beta_p is one horizon old, not past it.

    Float stamps put 1.3 - 1.2 above 0.1. The outlier frame keeps the prediction (valid, near the
    track); a second one in a row is past the horizon: the filter restarts from it, as after any
    gap (vision's own plausibility verdict judges a jump that large).
    """
    fus = AngleFusion(_cfg())
    for k in range(13):
        assert fus.step(k / 10, {'p': 0.1 + 1e-4 * k, 'f': None}).valid
    bridged = fus.step(1.3, {'p': 0.8, 'f': None})
    assert bridged.valid and bridged.used == () and abs(bridged.value - 0.1013) < 1e-3
    assert fus.counts['p']['gated'] == 1
    restarted = fus.step(1.4, {'p': 0.8, 'f': None})
    assert restarted.valid and restarted.value == pytest.approx(0.8)


def test_a_restart_starts_from_the_absolute_source_even_when_the_flow_is_tighter():
    """After a gap the filter restarts from beta_p, not from beta_f's accumulated value.

    beta_f has the smaller variance here (as the innovation recursion learns on a smooth flow);
    a restart from it had no absolute anchor, so the frame came out invalid although a valid
    beta_p was on it (at 10 fps with a camera frame a few ms late, on every such frame).
    """
    cfg = AngleFusionConfig(sources=(SourceConfig('p', initial_variance=(1.0 * DEG) ** 2),
                                     SourceConfig('f', relative=True,
                                                  initial_variance=(0.3 * DEG) ** 2)))
    fus = AngleFusion(cfg)
    for k in range(5):
        assert fus.step(k / 30, {'p': 0.10, 'f': 0.10}).valid
    restart = fus.step(0.6, {'p': 0.12, 'f': 0.05})      # 0.47 s later: past max_gap_s
    assert restart.valid and restart.used == ('p',)
    assert restart.value == pytest.approx(0.12)
    alone = AngleFusion(cfg).step(0.0, {'p': None, 'f': 0.05})
    assert not alone.valid                               # the flow alone still never steers


def _min_jerk(t: np.ndarray, start: float, duration: float, amplitude: float) -> np.ndarray:
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return amplitude * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)


@pytest.mark.parametrize('turn_s', [0.0, 0.2])
def test_sources_agreeing_on_a_quick_turn_are_followed_at_once(turn_s):
    """beta_p and beta_f both go to 15 deg in one frame (a step) or in 0.2 s (75 deg/s mean).

    Faster than the constant-rate model's 300 deg/s^2 allows; both innovations were gated and
    inflated both variances, and the state then crawled (the step still 9 deg short 1.7 s later,
    the camera-to-fusion graph test failed on it in CI). Now every frame is within 1.5 deg
    (the filter restarts at rest: a kept rate overshot the turn's end) and from 2 frames after
    the turn on within 0.6 deg.
    """
    rng = np.random.default_rng(3)
    t = np.arange(120) / 30.0
    truth = (15 * DEG * (t >= 2.0) if turn_s == 0.0 else _min_jerk(t, 2.0, turn_s, 15 * DEG))
    fus = AngleFusion(_cfg())
    out = [fus.step(t[k], {'p': truth[k] + rng.normal(0, 0.2 * DEG),
                           'f': truth[k] + rng.normal(0, 0.05 * DEG)}) for k in range(len(t))]
    assert all(o.valid for o in out)
    err = np.degrees(np.abs(np.array([o.value for o in out]) - truth))
    assert err.max() <= 1.5, f'max {err.max():.2f} deg at {t[err.argmax()]:.2f} s'
    assert err[t >= 2.0 + turn_s + 2 / 30.0].max() <= 0.6
    assert fus.counts['p']['manoeuvre'] >= 1


def test_a_jump_of_one_source_alone_is_still_gated():
    """beta_p jumps 15 deg while beta_f stays: no agreement, so no restart on it (gated)."""
    fus = AngleFusion(_cfg())
    for k in range(30):
        fus.step(k / 30, {'p': 0.1 + 1e-4 * k, 'f': 0.1 + 1e-4 * k})
    out = fus.step(1.0, {'p': 0.1 + 15 * DEG, 'f': 0.103})
    assert out.valid and abs(out.value - 0.103) < 0.2 * DEG
    assert fus.counts['p']['gated'] == 1 and fus.counts['p']['manoeuvre'] == 0


def _gain_run(scale_std: float, gain: float = 1.25):
    """A 20 deg turn in 1 s then a 1 s hold; beta_f reads ``gain`` x the turn, beta_p is right."""
    rng = np.random.default_rng(5)
    t = np.arange(60) / 30.0
    truth = 20 * DEG * np.clip(t, 0.0, 1.0)
    cfg = AngleFusionConfig(sources=(SourceConfig('p'), SourceConfig(
        'f', relative=True, scale_std=scale_std)))
    fus = AngleFusion(cfg)
    out = []
    for k in range(len(t)):
        bp = truth[k] + rng.normal(0.0, 0.3 * DEG)
        out.append(fus.step(t[k], {'p': bp, 'f': bp if k == 0 else gain * truth[k]}))
    return np.degrees(np.abs(np.array([o.value for o in out]) - truth)), fus


def test_a_flow_with_the_wrong_gain_loses_weight_as_it_travels():
    """beta_f 25 % high (a lever fitted wrong: measured 12 % median, up to 25 % per face).

    Its variance grows with the angle travelled since it was anchored, so the fused beta stays
    with beta_p (max 1.5 deg); trusted at its floor variance the flow pulled it 3+ deg off.
    """
    err, fus = _gain_run(0.1)
    assert err.max() <= 1.5, f'max {err.max():.2f} deg'
    assert fus.source_variance('f') > (1.5 * DEG) ** 2           # 20 deg travelled x 0.1
    untrusting, _ = _gain_run(0.0)
    assert untrusting.max() > 3.0


def test_a_flow_anchored_on_beta_p_is_trusted_again():
    """Vision re-anchors beta_f on beta_p (bit-identical values): its travel starts from zero."""
    _, fus = _gain_run(0.1)
    before = fus.source_variance('f')
    fus.step(2.0, {'p': 0.35, 'f': 0.35})
    assert before - fus.source_variance('f') >= 0.9 * (0.1 * 25 * DEG) ** 2   # 25 deg travelled


def test_bit_identical_source_is_frozen_and_ignored():
    """A source repeating its exact value 10 times stops being used."""
    fus = AngleFusion(_cfg())
    for k in range(30):
        out = fus.step(k / 30, {'p': 0.2, 'f': 0.2 + 1e-5 * k})
    assert out.used == ('f',)
    assert fus.counts['p']['frozen'] == 30 - 10


def test_stamps_must_not_go_back_and_config_is_checked():
    """An older stamp is refused; bad settings are ConfigErrors."""
    fus = AngleFusion(_cfg())
    fus.step(1.0, {'p': 0.0})
    with pytest.raises(ConfigError, match='older'):
        fus.step(0.5, {'p': 0.0})
    with pytest.raises(ConfigError, match='unique'):
        AngleFusionConfig(sources=(SourceConfig('a'), SourceConfig('a')))
    with pytest.raises(ConfigError, match='max_gap_s'):
        dataclasses.replace(_cfg(), max_gap_s=0.0)
    with pytest.raises(ConfigError, match='max_absent_s'):
        dataclasses.replace(_cfg(), max_absent_s=0.5)
