"""Host-side link rules: handshake, zero-first, link health, explicit zeros while unhealthy."""
from headchair_driver.core import (CmdVel, Fault, FrameParser, HelloAck, HostLink, LinkState,
                                   Status, Telemetry, decode, encode)
from headchair_driver.core import HOST_TO_CHAIR, Hello
from headchair_driver.core.host_link import FAULT_LINK, FAULT_PROTOCOL, FAULT_VERSION

OK = Status.HANDSHAKE_OK | Status.CMD_ACTIVE | Status.HOST_PRESENT


class Chair:
    """Minimal chair end built from the protocol functions: decodes what the host sends."""

    def __init__(self) -> None:
        self.parser = FrameParser(HOST_TO_CHAIR)
        self.seq = 0

    def read(self, data: bytes) -> list:
        return [decode(f) for f in self.parser.feed(data)]

    def send(self, msg) -> bytes:
        self.seq = (self.seq + 1) & 0xFF
        return encode(msg, self.seq)


def _cmds(msgs: list) -> list:
    return [(m.u, m.omega) for m in msgs if isinstance(m, CmdVel)]


def _connect(link: HostLink, chair: Chair, t: float) -> float:
    link.on_open(t)
    assert any(isinstance(m, Hello) for m in chair.read(link.tick(t)))
    link.feed(chair.send(HelloAck(1, 0, True)), t + 0.01)
    assert link.state is LinkState.CONNECTED
    return t + 0.02


def test_handshake_then_zero_first_then_the_command():
    """No CMD_VEL before HELLO_ACK on a fresh port; the first command after it is zero."""
    link, chair = HostLink(), Chair()
    link.on_open(0.0)
    assert _cmds(chair.read(link.tick(0.05, (0.4, 0.1)))) == []
    link.feed(chair.send(HelloAck(1, 0, True)), 0.06)
    assert _cmds(chair.read(link.tick(0.07, (0.4, 0.1)))) == [(0.0, 0.0)]
    assert _cmds(chair.read(link.tick(0.09, (0.4, 0.1)))) == [(0.4, 0.1)]


def test_reconnect_sends_zero_first():
    """Port closed: nothing is written; reopened: handshake, then zero before any command."""
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    link.tick(t)
    assert _cmds(chair.read(link.tick(t + 0.02, (0.5, 0.0)))) == [(0.5, 0.0)]
    link.on_close('unplugged')
    assert link.tick(t + 0.05, (0.5, 0.0)) == b'' and link.snapshot(t + 0.05).faults & FAULT_LINK
    chair = Chair()
    t2 = _connect(link, chair, t + 0.2)
    assert _cmds(chair.read(link.tick(t2, (0.2, 0.1)) + link.tick(t2 + 0.02, (0.2, 0.1)))) == [
        (0.0, 0.0), (0.2, 0.1)]
    assert link.reconnects == 1


def test_version_refused_raises_fault_and_blocks_commands():
    """A chair speaking another major version never receives CMD_VEL; FAULT_VERSION is set."""
    link, chair = HostLink(), Chair()
    link.on_open(0.0)
    link.tick(0.0)
    link.feed(chair.send(HelloAck(2, 0, False)), 0.01)
    assert link.state is LinkState.HANDSHAKING
    assert _cmds(chair.read(link.tick(0.3, (0.3, 0.0)))) == []
    snap = link.snapshot(0.3)
    assert snap.faults & FAULT_VERSION and snap.chair_version == (2, 0)
    assert 'refused' in snap.last_error


def test_silent_chair_drops_back_to_handshake_sending_zeros():
    """No telemetry for telemetry_timeout: back to handshaking, with explicit zeros.

    FAULT_LINK, HELLO again, an explicit zero every period meanwhile (never silence), zero first
    once back.
    """
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    for k in range(25):  # ticks keep running, telemetry stops
        link.tick(t + 0.02 * k, (0.3, 0.0))
    msgs = chair.read(link.tick(t + 0.6, (0.3, 0.0)))
    assert link.state is LinkState.HANDSHAKING and any(isinstance(m, Hello) for m in msgs)
    assert _cmds(msgs) == [(0.0, 0.0)]
    assert _cmds(chair.read(link.tick(t + 0.62, (0.3, 0.0)))) == [(0.0, 0.0)]
    assert link.snapshot(t + 0.6).faults & FAULT_LINK
    assert 'no telemetry' in link.last_error
    link.feed(chair.send(HelloAck(1, 0, True)), t + 0.63)
    assert link.state is LinkState.CONNECTED
    assert _cmds(chair.read(link.tick(t + 0.64, (0.3, 0.0)))) == [(0.0, 0.0)]


def test_chair_that_dropped_the_handshake_is_not_connected():
    """Telemetry without HANDSHAKE_OK (the chair timed the host out).

    HANDSHAKING at once, zeros and HELLO, CONNECTED again only after a new HELLO_ACK.
    """
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    link.tick(t)
    link.feed(chair.send(Telemetry(0.0, 0.0, Status.HOST_PRESENT, Fault.CMD_TIMEOUT, 0)), t + 0.01)
    assert link.state is LinkState.HANDSHAKING and 'dropped the handshake' in link.last_error
    msgs = chair.read(link.tick(t + 0.02, (0.3, 0.0)))
    assert _cmds(msgs) == [(0.0, 0.0)] and any(isinstance(m, Hello) for m in msgs)
    link.feed(chair.send(HelloAck(1, 0, True)), t + 0.03)
    assert link.state is LinkState.CONNECTED


def test_stalled_host_loop_re_handshakes():
    """A host loop stalled past telemetry_timeout (SIGSTOP) handshakes again, sending zeros.

    It cannot know the chair kept its handshake, even with telemetry that reads as fresh.
    """
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    link.tick(t, (0.3, 0.0))
    link.feed(chair.send(Telemetry(0.0, 0.0, OK, Fault.NONE, 0)), t + 2.0)  # buffered, read late
    msgs = chair.read(link.tick(t + 2.0, (0.3, 0.0)))
    assert link.state is LinkState.HANDSHAKING and 'stalled' in link.last_error
    assert _cmds(msgs) == [(0.0, 0.0)] and any(isinstance(m, Hello) for m in msgs)


def test_errors_and_gaps_counted_and_flagged_for_a_while():
    """CRC errors, malformed headers and sequence gaps are counted; FAULT_PROTOCOL lasts 1 s."""
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    tm = Telemetry(0.1, 0.0, OK, Fault.NONE, 0)
    bad = bytearray(chair.send(tm))
    bad[-1] ^= 0xFF
    chair.seq += 2  # two frames lost on the wire
    got = link.feed(bytes(bad) + b'\xaa\x55\x09\x82\x00' + chair.send(tm), t)
    assert len(got) == 1 and got[0] == tm
    snap = link.snapshot(t)
    assert (snap.stats.crc_errors, snap.stats.malformed, snap.seq_gaps) == (1, 1, 0)
    link.feed(chair.send(tm), t + 0.02)
    chair.seq += 3
    link.feed(chair.send(tm), t + 0.04)
    snap = link.snapshot(t + 0.04)
    assert snap.seq_gaps == 3 and snap.faults & FAULT_PROTOCOL
    assert not link.snapshot(t + 1.1).faults & FAULT_PROTOCOL


def test_chair_faults_map_to_chair_state_flags():
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    link.feed(chair.send(Telemetry(0.0, 0.0, OK, Fault.ESTOP | Fault.MOTOR, 0)), t)
    assert link.snapshot(t).faults & (16 | 8) == 24


def test_random_noise_on_the_line_never_crashes_or_moves_anything():
    """Seeded byte soup between telemetry frames: no exception, no invented telemetry."""
    import random
    rng = random.Random(21)
    link, chair = HostLink(), Chair()
    t = _connect(link, chair, 0.0)
    tm = Telemetry(0.2, 0.1, OK, Fault.NONE, 0)
    got = []
    for i in range(300):
        soup = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 60)))
        got += link.feed(soup + b'\x00' * 12 + chair.send(tm), t + 0.01 * i)
    assert len(got) >= 290 and all(g == tm for g in got)
    assert link.state is LinkState.CONNECTED
