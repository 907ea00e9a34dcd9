"""Chair-side protocol rules: handshake gate, 100 ms neutral watchdog, counters, telemetry."""
import pytest

from headchair_driver.core import (CHAIR_TO_HOST, CmdVel, Fault, FrameParser, Heartbeat, Hello,
                                   HelloAck, Status, Telemetry, decode, encode)
from headchair_sim.core import ChairParams, steady_state_velocity
from headchair_sim.core.chair_firmware import ChairFirmware, FirmwareConfig


def _replies(data: bytes) -> list:
    return [decode(f) for f in FrameParser(CHAIR_TO_HOST).feed(data)]


def _handshaken(t: float = 0.0) -> ChairFirmware:
    fw = ChairFirmware()
    assert _replies(fw.feed(encode(Hello(), 0), t)) == [HelloAck(1, 0, True)]
    return fw


def test_commands_before_handshake_are_refused():
    """A chair must not move for a host that never said HELLO."""
    fw = ChairFirmware()
    fw.feed(encode(CmdVel(0.5, 0.0), 0), 0.0)
    assert fw.target(0.01) == (0.0, 0.0) and fw.counters.refused_commands == 1


def test_neutral_within_100_ms_of_last_command():
    """The target holds the command for 80 ms after the last CMD_VEL, then is zero."""
    fw = _handshaken(0.95)
    fw.feed(encode(CmdVel(0.5, 0.2), 1), 1.0)
    assert fw.target(1.079) == (0.5, 0.2)
    assert fw.target(1.081) == (0.0, 0.0)
    fw.feed(encode(Heartbeat(), 2), 1.05)  # heartbeats never sustain motion
    assert fw.target(1.095) == (0.0, 0.0)
    tm = _replies(fw.telemetry(1.1))[0]
    assert tm.faults & Fault.CMD_TIMEOUT and not tm.status & Status.CMD_ACTIVE


def test_wrong_major_version_refused():
    fw = ChairFirmware()
    assert _replies(fw.feed(encode(Hello(2, 0), 0), 0.0)) == [HelloAck(1, 0, False)]
    fw.feed(encode(CmdVel(0.5, 0.0), 1), 0.01)
    assert fw.target(0.02) == (0.0, 0.0)
    assert _replies(fw.telemetry(0.03))[0].faults & Fault.VERSION


def test_silent_host_drops_handshake():
    """No valid frame for 0.5 s: handshake dropped, commands refused until HELLO again."""
    fw = _handshaken()
    fw.advance(0.6)
    fw.feed(encode(CmdVel(0.5, 0.0), 1), 0.6)
    assert fw.counters.refused_commands == 1 and fw.counters.host_losses == 1


def test_garbage_and_bad_crc_counted_and_commands_still_accepted():
    """Noise on the host line is skipped and counted; the next good command is applied."""
    fw = _handshaken()
    bad = bytearray(encode(CmdVel(9.0, 9.0), 1))
    bad[6] ^= 0x01
    fw.feed(b'\x00\x13\x37' * 10 + bytes(bad) + encode(CmdVel(0.3, 0.0), 2), 0.1)
    s = fw.parser.stats
    assert (s.crc_errors, s.bytes_skipped) == (1, 30 + len(bad))
    assert fw.target(0.11) == (0.3, 0.0) and fw.rx_seq.gaps == 1


def test_telemetry_reports_model_velocity_and_acknowledges_seq():
    """Holding a command, telemetry converges to the Eq. 29 steady state and echoes its SEQ."""
    fw = _handshaken()
    t, seq = 0.0, 1
    while t < 4.0:
        fw.feed(encode(CmdVel(0.5, 0.3), seq), t)
        t, seq = t + 0.02, (seq + 1) & 0xFF
    tm = _replies(fw.telemetry(t))[0]
    assert isinstance(tm, Telemetry) and tm.last_cmd_seq == seq - 1
    assert (tm.u, tm.omega) == pytest.approx(steady_state_velocity(0.5, 0.3), abs=2e-3)


def test_velocity_noise_is_seeded():
    """Same seed, same noisy telemetry; noise std as configured."""
    cfg = FirmwareConfig(velocity_noise=(0.01, 0.02), seed=4)
    a, b = ChairFirmware(ChairParams(), cfg), ChairFirmware(ChairParams(), cfg)
    us = [_replies(a.telemetry(i * 0.02))[0].u for i in range(400)]
    assert us == [_replies(b.telemetry(i * 0.02))[0].u for i in range(400)]
    mean = sum(us) / len(us)
    std = (sum((u - mean) ** 2 for u in us) / len(us)) ** 0.5
    assert 0.008 < std < 0.012


def test_random_noise_never_crashes_and_never_commands():
    """Seeded byte soup only (no valid CMD_VEL inside): the target never leaves zero."""
    import random
    rng = random.Random(8)
    fw = _handshaken()
    for i in range(300):
        t = 0.01 * i
        fw.feed(bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 60))), t)
        if i % 10 == 0:
            fw.feed(encode(Hello(), 0), t)  # keep the handshake alive
        assert fw.target(t) == (0.0, 0.0)
    assert fw.parser.stats.bytes_skipped > 5000 and fw.counters.commands == 0
