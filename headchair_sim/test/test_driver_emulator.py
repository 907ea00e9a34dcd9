"""driver_node against the chair emulator over a real pty: tracking, timeouts, unplug, noise."""
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from headchair_msgs.msg import ChairState
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from headchair_driver.core import Fault, Status, Telemetry, encode
from headchair_driver.driver_node import DriverNode
from headchair_sim.chair_emulator import ChairEmulator
from headchair_sim.core import steady_state_velocity


@pytest.fixture
def driver(spinner, chair_link):
    node = DriverNode(context=spinner.context, parameter_overrides=[
        Parameter('port', value=chair_link), Parameter('reconnect_backoff_max', value=0.4)])
    return spinner.add(node)


def _subscribe(spinner, collector_factory, msg_type, topic):
    c = collector_factory()
    spinner._nodes[0].create_subscription(msg_type, topic, c, 50)
    return c


def _diag(msg) -> dict:
    return {kv.key: kv.value for kv in msg.status[0].values}


def test_driver_tracks_commands_through_the_emulator(spinner, emulator, driver, cmd_source,
                                                     collector_factory):
    """Measured u, omega on ChairState and /odom reach the model's steady state for the command."""
    states = _subscribe(spinner, collector_factory, ChairState, '/headchair/chair_state')
    odom = _subscribe(spinner, collector_factory, Odometry, '/odom')
    cmd_source.command = (0.5, 0.3)
    want = steady_state_velocity(0.5, 0.3)
    assert spinner.spin_until(lambda: states.last is not None
                              and abs(states.last.linear_velocity - want[0]) < 0.01
                              and abs(states.last.angular_velocity - want[1]) < 0.01, 8.0)
    assert states.last.link_state == ChairState.LINK_CONNECTED
    assert states.last.fault_flags == ChairState.FAULT_NONE
    assert emulator.firmware.target(time.monotonic()) == (0.5, 0.3)
    o = odom.last
    assert o.header.frame_id == 'odom' and o.child_frame_id == 'base_link'
    assert o.pose.pose.position.x > 0.2 and o.pose.pose.orientation.z > 0.05
    assert o.twist.twist.linear.x == pytest.approx(want[0], abs=0.03)


def test_stale_cmd_vel_is_replaced_by_zero(spinner, emulator, driver, cmd_source,
                                           collector_factory):
    """0.2 s after the last /cmd_vel the driver itself commands zero (chair still hears it)."""
    states = _subscribe(spinner, collector_factory, ChairState, '/headchair/chair_state')
    cmd_source.command = (0.4, 0.0)
    assert spinner.spin_until(lambda: emulator.firmware.target(time.monotonic()) == (0.4, 0.0), 6.0)
    cmd_source.command = None
    stopped_at = time.monotonic()
    assert spinner.spin_until(lambda: emulator.target_history[-1][1] == (0.0, 0.0), 3.0)
    held = emulator.target_history[-1][0] - stopped_at
    assert 0.15 < held < 0.35, held  # the 0.2 s timeout, not the emulator's 80 ms watchdog
    n = emulator.firmware.counters.commands
    assert spinner.spin_until(lambda: emulator.firmware.counters.commands > n + 5, 2.0)
    assert emulator.target_history[-1][1] == (0.0, 0.0)  # zero commands keep arriving
    assert states.last.fault_flags & ChairState.FAULT_CMD_TIMEOUT


def test_unplug_reconnects_and_resumes_only_with_fresh_commands(spinner, chair_link, driver,
                                                                cmd_source, collector_factory):
    """Port vanishes -> LINK_DISCONNECTED.

    After it returns: zero, old commands never replayed, and the fresh command ramps from zero
    (after a fresh activation), never a step.
    """
    states = _subscribe(spinner, collector_factory, ChairState, '/headchair/chair_state')
    first = ChairEmulator(link=chair_link).start()
    cmd_source.command = (0.5, 0.0)
    try:
        assert spinner.spin_until(
            lambda: first.firmware.target(time.monotonic()) == (0.5, 0.0), 6.0)
    finally:
        first.close()  # unplug: the pty and its link disappear
    assert spinner.spin_until(lambda: states.last.link_state == ChairState.LINK_DISCONNECTED, 3.0)
    assert states.last.fault_flags & ChairState.FAULT_LINK
    cmd_source.command = (0.6, 0.2)  # commands during the outage...
    spinner.spin_for(0.2)
    cmd_source.command = None        # ...stop; the last is < 0.2 s old at reconnect
    second = ChairEmulator(link=chair_link).start()
    try:
        assert spinner.spin_until(lambda: second.firmware.counters.commands >= 10, 5.0)
        assert [t for _, t in second.target_history] == [(0.0, 0.0)]
        assert spinner.spin_until(lambda: states.last.link_state == ChairState.LINK_CONNECTED, 2.0)
        cmd_source.command = (0.2, -0.1)  # fresh
        assert spinner.spin_until(
            lambda: second.firmware.target(time.monotonic()) == (0.2, -0.1), 3.0)
        history = [t for _, t in second.target_history]
        assert history[0] == (0.0, 0.0) and history[-1] == (0.2, -0.1)
        assert all(0.0 <= u <= 0.2 and -0.1 <= w <= 0.0 for u, w in history), history
        assert len(history) >= 6, history  # 1.0 m/s^2 at 50 Hz: 0.02 m/s per command
    finally:
        second.close()
    diags = _subscribe(spinner, collector_factory, DiagnosticArray, '/diagnostics')
    assert spinner.spin_until(lambda: diags.last is not None, 3.0)
    assert int(_diag(diags.last)['reconnects']) >= 1


def test_garbage_and_bad_frames_from_the_chair_are_counted(spinner, emulator, driver, cmd_source,
                                                           collector_factory):
    """Noise, a bad-CRC and a malformed frame on the chair line: exact counts, link stays up."""
    diags = _subscribe(spinner, collector_factory, DiagnosticArray, '/diagnostics')
    states = _subscribe(spinner, collector_factory, ChairState, '/headchair/chair_state')
    cmd_source.command = (0.3, 0.0)
    assert spinner.spin_until(lambda: states.last is not None
                              and states.last.link_state == ChairState.LINK_CONNECTED, 6.0)
    bad = bytearray(encode(Telemetry(5.0, 5.0, Status.NONE, Fault.NONE, 0), 9))
    bad[6] ^= 0x04
    emulator.inject(bytes(range(0x20, 0x20 + 100)) + bytes(bad) + b'\xaa\x55\x09\x82\x00')
    n = len(states)
    assert spinner.spin_until(
        lambda: diags.last is not None and _diag(diags.last)['crc_errors'] == '1', 4.0)
    d = _diag(diags.last)
    assert (d['malformed_frames'], d['link_state']) == ('1', 'CONNECTED')
    assert int(d['bytes_skipped']) == 100 + len(bad) + 5
    assert diags.last.status[0].level == b'\x01'  # WARN while errors are recent
    assert spinner.spin_until(lambda: len(states) > n + 10, 2.0)
    assert all(abs(s.linear_velocity) < 1.0 for s in states.msgs[n:])  # the 5 m/s frame was dropped


def test_estop_stops_the_chair_even_with_fresh_commands(spinner, emulator, driver, cmd_source):
    """A latched /headchair/estop true zeroes the chair while /cmd_vel keeps coming."""
    from std_msgs.msg import Bool

    from headchair_common.qos import latched_qos
    pub = cmd_source.create_publisher(Bool, '/headchair/estop', latched_qos())
    cmd_source.command = (0.3, 0.0)
    now = time.monotonic
    assert spinner.spin_until(lambda: emulator.firmware.target(now()) == (0.3, 0.0), 6.0)
    pub.publish(Bool(data=True))
    assert spinner.spin_until(lambda: emulator.target_history[-1][1] == (0.0, 0.0), 2.0)
    spinner.spin_for(0.3)
    assert emulator.target_history[-1][1] == (0.0, 0.0)
    pub.publish(Bool(data=False))
    assert spinner.spin_until(lambda: emulator.firmware.target(now()) == (0.3, 0.0), 2.0)


def test_a_second_driver_cannot_share_the_port(emulator, chair_link):
    """The port is opened exclusively: a second host is refused (and retries), not mixed in."""
    import threading

    from headchair_driver.core import HostLink, LinkState
    from headchair_driver.serial_worker import SerialWorker
    events = {1: [], 2: []}
    opened = threading.Event()

    def on_event(i):
        def cb(sev, text):
            events[i].append((sev, text))
            if i == 2 and 'cannot open' in text:
                opened.set()
        return cb

    first = SerialWorker(chair_link, 115200, HostLink(), 50.0, lambda *a: None, on_event(1))
    first.start()
    try:
        deadline = time.monotonic() + 5.0
        while first.snapshot().state is not LinkState.CONNECTED and time.monotonic() < deadline:
            time.sleep(0.01)
        assert first.snapshot().state is LinkState.CONNECTED
        second = SerialWorker(chair_link, 115200, HostLink(), 50.0, lambda *a: None, on_event(2))
        second.start()
        try:
            assert opened.wait(3.0), events[2]
            assert second.snapshot().state is LinkState.DISCONNECTED
        finally:
            second.stop()
        assert first.snapshot().state is LinkState.CONNECTED
    finally:
        first.stop()


def test_chair_estop_and_sequence_gaps_reach_chair_state_and_diagnostics(
        spinner, emulator, driver, cmd_source, collector_factory):
    """The chair's own stop shows as FAULT_ESTOP (target zero); lost frames as sequence gaps."""
    states = _subscribe(spinner, collector_factory, ChairState, '/headchair/chair_state')
    diags = _subscribe(spinner, collector_factory, DiagnosticArray, '/diagnostics')
    cmd_source.command = (0.3, 0.0)
    now = time.monotonic
    assert spinner.spin_until(lambda: emulator.firmware.target(now()) == (0.3, 0.0), 6.0)
    emulator.toggle_estop()
    assert spinner.spin_until(lambda: states.last.fault_flags & ChairState.FAULT_ESTOP, 2.0)
    assert emulator.firmware.target(now()) == (0.0, 0.0)
    emulator.toggle_estop()
    assert spinner.spin_until(lambda: not states.last.fault_flags & ChairState.FAULT_ESTOP, 2.0)
    with emulator.lock:
        emulator.firmware._tx_seq = (emulator.firmware._tx_seq + 3) & 0xFF  # 3 frames "lost"
    assert spinner.spin_until(
        lambda: diags.last is not None and _diag(diags.last)['sequence_gaps'] == '3', 3.0)
