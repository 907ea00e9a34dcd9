"""chair_emulator as a real process behind a real pty: ready line, link, hang-ups, bad bytes."""
import os
import re
import signal
import subprocess
import sys
import time

import pytest
import serial

from headchair_driver.core import (CHAIR_TO_HOST, CmdVel, FrameParser, Hello, HelloAck, Status,
                                   Telemetry, decode, encode)

# The console script next to the interpreter running the tests: wherever the checkout lives.
EXE = os.path.join(os.path.dirname(sys.executable), 'chair_emulator')


def _read_until(ser: serial.Serial, parser: FrameParser, pred, timeout: float = 3.0) -> list:
    """Collect decoded frames until ``pred(msgs)`` holds or the deadline passes."""
    msgs: list = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not pred(msgs):
        msgs += [decode(f) for f in parser.feed(ser.read(max(1, ser.in_waiting)))]
    return msgs


def _handshake(ser: serial.Serial, parser: FrameParser) -> list:
    ser.write(encode(Hello(), 0))
    msgs = _read_until(ser, parser, lambda m: any(isinstance(x, Telemetry) and
                                                  x.status & Status.HANDSHAKE_OK for x in m))
    assert HelloAck(1, 0, True) in msgs
    return msgs


@pytest.fixture
def emulator(tmp_path):
    link = tmp_path / 'chair'
    proc = subprocess.Popen([EXE, '--link', str(link)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()  # blocks until READY (or EOF if it died)
        yield proc, line, link
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=5)


def test_ready_line_and_symlink_point_at_the_pty(emulator):
    """The process announces 'READY <pty> <link>' and the link resolves to that pty."""
    proc, line, link = emulator
    m = re.fullmatch(r'READY (/dev/pts/\d+) (\S+)\n', line)
    assert m, line
    assert m.group(2) == str(link) and os.path.realpath(link) == m.group(1)


def test_survives_hangups_and_counts_bad_bytes_exactly(emulator):
    """Host closes/reopens twice, sends garbage, a bad CRC and a truncated frame: all counted."""
    proc, _, link = emulator
    with serial.Serial(str(link), 115200, timeout=0.05) as ser:
        parser = FrameParser(CHAIR_TO_HOST)
        _handshake(ser, parser)
        bad = bytearray(encode(CmdVel(2.0, 2.0), 1))
        bad[5] ^= 0x80
        ser.write(bytes(range(0x10, 0x10 + 30)) + bytes(bad) + encode(CmdVel(0.1, 0.0), 2)[:6]
                  + encode(CmdVel(0.4, 0.0), 3))
        msgs = _read_until(ser, parser, lambda m: any(isinstance(x, Telemetry) and
                                                      x.last_cmd_seq == 3 for x in m))
        assert any(isinstance(x, Telemetry) and x.last_cmd_seq == 3 for x in msgs)
    for _ in range(2):  # hang up, come back: the emulator must still be there and handshake
        assert proc.poll() is None
        with serial.Serial(str(link), 115200, timeout=0.05) as ser:
            _handshake(ser, FrameParser(CHAIR_TO_HOST))
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=5)
    assert proc.returncode == 0
    assert re.search(r'1 commands, 0 refused, 2 CRC errors, 0 malformed, 47 bytes skipped',
                     err), err
    assert not os.path.lexists(link)


def _telemetry(msgs: list) -> list:
    return [m for m in msgs if isinstance(m, Telemetry)]


def test_estop_by_signal_stops_the_chair_and_never_hangs_it(emulator):
    """`kill -USR1` on the running emulator while a host drives it at 50 Hz.

    A press sets ESTOP and zeroes the chair, a release clears it; a burst of 300 signals (many
    land while the loop holds its lock) never hangs the loop; SIGTERM still ends it cleanly.
    """
    from headchair_driver.core import Fault
    proc, _, link = emulator
    with serial.Serial(str(link), 115200, timeout=0.002) as ser:
        parser = FrameParser(CHAIR_TO_HOST)
        _handshake(ser, parser)
        seq = [1]

        def drive(seconds: float, signals: int = 0) -> list:
            """Send CMD_VEL (0.3, 0) at ~50 Hz for ``seconds``; return the telemetry received.

            With ``signals``, one SIGUSR1 per loop (about every 2 ms) until that many are sent.
            """
            msgs: list = []
            end, next_cmd = time.monotonic() + seconds, 0.0
            while time.monotonic() < end or signals > 0:
                if signals > 0:
                    os.kill(proc.pid, signal.SIGUSR1)
                    signals -= 1
                if time.monotonic() >= next_cmd:
                    ser.write(encode(CmdVel(0.3, 0.0), seq[0] & 0xFF))
                    seq[0], next_cmd = seq[0] + 1, time.monotonic() + 0.02
                msgs += [decode(f) for f in parser.feed(ser.read(max(1, ser.in_waiting)))]
            return _telemetry(msgs)

        def press() -> None:
            subprocess.run(['kill', '-USR1', str(proc.pid)], check=True)

        assert drive(1.0)[-1].u > 0.1                     # moving
        press()
        tm = drive(2.0)
        assert tm[-1].faults & Fault.ESTOP and abs(tm[-1].u) < 0.01  # commands keep coming
        press()
        tm = drive(1.5)
        assert not tm[-1].faults & Fault.ESTOP and tm[-1].u > 0.1   # same commands drive again
        drive(0.0, signals=300)
        tm = drive(0.5)
        assert len(tm) >= 15, 'the emulator stopped sending telemetry after a burst of SIGUSR1'
        if tm[-1].faults & Fault.ESTOP:                   # signals coalesce: either state is fine
            press()
        tm = drive(1.5)
        assert not tm[-1].faults & Fault.ESTOP and tm[-1].u > 0.1
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=5)
    assert proc.returncode == 0
    assert err.count('estop pressed') == err.count('estop released') >= 2, err
