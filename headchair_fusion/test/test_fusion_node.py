"""fusion_node on a real DDS graph: stamps, fusion, missing / NaN / out-of-order inputs."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from headchair_msgs.msg import HeadAngles
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from headchair_common.stamps import seconds_to_stamp, stamp_to_seconds
from headchair_fusion.fusion_node import FusionNode

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
MAX_AGE = 0.5
DEG = math.pi / 180.0


def _msg(t: float, beta: float, source: int, valid: bool = True, alpha: float = math.nan):
    m = HeadAngles()
    m.header.stamp = seconds_to_stamp(t)
    m.beta, m.beta_valid, m.beta_variance = beta, valid, 1e-4
    m.alpha, m.alpha_valid = alpha, not math.isnan(alpha)
    m.gamma, m.gamma_valid = math.nan, False
    m.source = source
    return m


@pytest.fixture
def graph(spinner, collector_factory):
    """fusion_node plus a test node publishing both pose topics and collecting the outputs.

    Max_age_s 0.5 s instead of 0.1 s: the in-process executor of a loaded test machine may hold
    a message that long; the age rule itself is what the stale-stamp test checks.
    """
    from rclpy.parameter import Parameter
    fusion = spinner.add(FusionNode(context=spinner.context, parameter_overrides=[
        Parameter('max_age_s', value=MAX_AGE)]))
    io = spinner.add(Node('fusion_test_io', context=spinner.context))
    head, diag = collector_factory(), collector_factory()
    io.create_subscription(HeadAngles, '/headchair/head', head, QOS)
    io.create_subscription(DiagnosticArray, '/diagnostics', diag, QOS)
    pubs = (io.create_publisher(HeadAngles, '/headchair/pose/homography', QOS),
            io.create_publisher(HeadAngles, '/headchair/pose/flow', QOS))
    assert spinner.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs) and
                              fusion.count_publishers('/headchair/head') > 0, 5.0)
    assert spinner.spin_until(lambda: io.count_publishers('/headchair/head') > 0, 5.0)
    spinner.spin_for(0.2)  # let the subscription to /headchair/head match
    return spinner, pubs, head, diag


def _send(spinner, pubs, t, beta_p, beta_f, p_valid=True):
    pubs[0].publish(_msg(t, beta_p, HeadAngles.SOURCE_HOMOGRAPHY, p_valid))
    pubs[1].publish(_msg(t, beta_f, HeadAngles.SOURCE_OPTICAL_FLOW))


def _diag_value(diag, key):
    for arr in reversed(diag.msgs):
        for st in arr.status:
            if st.name.startswith('headchair_fusion'):
                return {kv.key: kv.value for kv in st.values}[key]
    return None


def test_publishes_fused_beta_with_the_camera_stamp(graph):
    """Each frame is published once, stamped with its camera stamp, source fused, with variance."""
    spinner, pubs, head, _ = graph
    t0 = time.time()
    for k in range(10):
        _send(spinner, pubs, t0 + k / 30, 0.10 + 0.001 * k, 0.10 + 0.001 * k)
        spinner.spin_until(lambda: time.time() >= t0 + (k + 1) / 30, 1.0)  # stamps = real time
    assert spinner.spin_until(lambda: len(head) >= 10, 5.0)
    stamps = [stamp_to_seconds(m.header.stamp) for m in head.msgs]
    assert stamps == pytest.approx([t0 + k / 30 for k in range(10)], abs=1e-6)
    last = head.last
    assert last.source == HeadAngles.SOURCE_FUSED and last.beta_valid
    assert last.beta == pytest.approx(0.109, abs=0.002)
    assert 0 < last.beta_variance < 1e-3


def test_beta_p_absent_is_invalid_and_silence_is_invalid_by_the_stamp(graph):
    """No beta_p.

    Invalid from the second frame without it (beta_f alone may not steer); inputs stop: an invalid,
    NaN pose once the last valid one is max_age_s old by its camera stamp.
    """
    spinner, pubs, head, _ = graph
    for k in range(15):  # stamped now: old poses are refused
        _send(spinner, pubs, time.time(), 0.0 if k < 5 else math.nan, 0.002 * k, p_valid=k < 5)
        spinner.spin_for(1 / 30)
    assert spinner.spin_until(lambda: len(head) >= 15, 5.0)
    valid = [m.beta_valid for m in head.msgs[:15]]
    # one frame (<= max_absent_s, 0.04 s) without beta_p may be bridged, never two
    assert valid[:5] == [True] * 5 and valid[6:] == [False] * 9
    for k in range(15, 20):
        _send(spinner, pubs, time.time(), 0.001 * k, 0.002 * k)
        spinner.spin_for(1 / 30)
    assert spinner.spin_until(lambda: len(head) >= 20, 5.0)
    assert head.msgs[19].beta_valid
    last_valid = stamp_to_seconds(head.msgs[19].header.stamp)
    n = len(head)
    assert spinner.spin_until(lambda: len(head) > n, 2.0)
    gone = head.last
    assert not gone.beta_valid and math.isnan(gone.beta) and not gone.alpha_valid
    assert MAX_AGE <= stamp_to_seconds(gone.header.stamp) - last_valid <= MAX_AGE + 0.05 + 0.1


def test_nan_and_out_of_order_inputs_are_rejected_and_counted(graph):
    """A valid-flagged NaN and a stale stamp are not fused; /diagnostics counts them."""
    spinner, pubs, head, diag = graph
    t0 = time.time()
    for k in range(5):
        _send(spinner, pubs, t0 + k / 30, 0.05, 0.05)
        spinner.spin_until(lambda: time.time() >= t0 + (k + 1) / 30, 1.0)
    pubs[0].publish(_msg(t0 + 5 / 30, math.nan, HeadAngles.SOURCE_HOMOGRAPHY))
    pubs[1].publish(_msg(t0 + 4 / 30, 0.05, HeadAngles.SOURCE_OPTICAL_FLOW))  # fresh, repeated
    assert spinner.spin_until(lambda: _diag_value(diag, 'out_of_order_rejected') == '1', 5.0), \
        (_diag_value(diag, 'out_of_order_rejected'), _diag_value(diag, 'stale_rejected'))
    assert _diag_value(diag, 'nan_rejected') == '1'
    assert all(math.isfinite(m.beta) for m in head.msgs if m.beta_valid)
    assert all(stamp_to_seconds(m.header.stamp) <= t0 + 4 / 30 + 1e-6 or not m.beta_valid
               for m in head.msgs)


def test_old_stamps_are_refused_and_counted(graph):
    """Poses stamped 2 s ago (a backlog released after a freeze) are refused.

    Never fused or published as valid; /diagnostics counts them; fresh ones right after are fused.
    """
    spinner, pubs, head, diag = graph
    t0 = time.time() - 2.0
    for k in range(10):
        _send(spinner, pubs, t0 + k / 100, 0.3, 0.3)
    assert spinner.spin_until(lambda: _diag_value(diag, 'stale_rejected') == '20', 5.0)
    assert not any(m.beta_valid for m in head.msgs)
    t1 = time.time()
    for k in range(3):
        _send(spinner, pubs, time.time(), 0.1 + 0.001 * k, 0.1 + 0.001 * k)
        spinner.spin_for(1 / 30)
    assert spinner.spin_until(lambda: any(m.beta_valid for m in head.msgs), 2.0)
    assert all(stamp_to_seconds(m.header.stamp) >= t1 - 1e-6 for m in head.msgs if m.beta_valid)


def test_a_10_fps_camera_a_few_ms_late_keeps_the_fused_pose_valid(graph):
    """The paper's 10 fps with a real camera's timing: every frame with a valid beta_p is valid.

    Frame stamps 96-104 ms apart and one frame 50 ms late (the intervals recorded from
    camera_node at 10 fps: 48-150 ms). A frame just over one period after the last accepted one
    restarted the filter from beta_f, whose learned variance is the smaller on a smooth flow, and
    came out invalid: the head-turn gate then stopped the chair mid-turn (test_slide_chain).
    """
    spinner, pubs, head, _ = graph
    rng = np.random.default_rng(3)
    gaps = [0.1, 0.102, 0.098, 0.104, 0.096, 0.101, 0.15, 0.05] * 4
    t = time.time()
    for k, gap in enumerate(gaps):
        beta = 0.2 * math.sin(0.5 * k * 0.1)
        _send(spinner, pubs, t, beta + rng.normal(0.0, 0.3 * DEG), beta)
        t += gap
        spinner.spin_until(lambda: time.time() >= t, 1.0)  # stamps = real time
    assert spinner.spin_until(lambda: len(head) >= len(gaps), 5.0)
    valid = [m.beta_valid for m in head.msgs[:len(gaps)]]
    assert all(valid), f'invalid fused frames: {[k for k, v in enumerate(valid) if not v]}'


def test_rejects_unknown_variance_mode(spinner):
    """A misspelt variance_mode is refused at start, not silently replaced."""
    from rclpy.parameter import Parameter
    with pytest.raises(ValueError, match='variance_mode'):
        FusionNode(context=spinner.context,
                   parameter_overrides=[Parameter('variance_mode', value='papr')])
