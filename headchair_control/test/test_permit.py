"""GatePermit: what the gate's heartbeat allows dynamic_node, by stamps and activations."""
from headchair_control.core import GatePermit, GateState

A = GateState.ACTIVE


def test_needs_a_fresh_active_heartbeat_begun_after_its_own_start():
    p = GatePermit(0.25, started_at=10.0)
    assert not p.check(10.1)[0]                           # no heartbeat yet
    p.on_status(10.1, A, active_since=9.0, activation=3)  # activation older than the start
    ok, why = p.check(10.15)
    assert not ok and 'before' in why and p.following == 0
    p.on_status(10.2, A, active_since=10.2, activation=4)
    assert p.check(10.25) == (True, 'tracking') and p.following == 4
    ok, why = p.check(10.2 + 0.26)                        # heartbeat stale by its stamp
    assert not ok and 'old' in why


def test_a_fault_stop_needs_a_new_activation_and_stopping_only_finishes_a_followed_one():
    p = GatePermit(0.25, started_at=0.0)
    p.on_status(1.0, A, 0.5, 1)
    assert p.check(1.0)[0]
    p.on_status(1.05, GateState.STOPPING, 0.0, 1)         # the gate fades: keep following it
    assert p.check(1.05)[0]
    p.fault(1.1, 'control loop stalled 2.00 s')
    p.on_status(1.15, A, 0.5, 1)
    assert not p.check(1.15)[0]                           # same activation after the stall
    p.on_status(1.2, GateState.STOPPING, 0.0, 1)
    assert not p.check(1.2)[0]                            # a fade it no longer follows
    p.on_status(1.3, A, 1.3, 2)
    assert p.check(1.3)[0] and p.following == 2
    p.on_status(1.35, GateState.WAIT_NEUTRAL, 0.0, 2)
    assert not p.check(1.35)[0] and p.following == 0
