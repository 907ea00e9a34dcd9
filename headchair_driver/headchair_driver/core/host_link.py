"""Host side of the chair link: handshake, link health, zero-first resume, error counters.

Pure state machine with no I/O and no clock of its own: the serial worker feeds it received bytes
and asks it, at the command rate, what to send; which velocity may be sent is CommandGuard's
decision. CONNECTED means the chair answered a handshake and its telemetry still says it holds
that handshake: a chair that dropped it (host silent too long), a silent chair or a host loop
that stalled all go back to HANDSHAKING, which keeps sending explicit zero CMD_VEL frames next to
the HELLOs. Times are monotonic seconds supplied by the caller.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

from headchair_driver.core.errors import ProtocolError
from headchair_driver.core.framing import FrameParser, ParserStats, SequenceTracker
from headchair_driver.core.messages import (CHAIR_TO_HOST, PROTOCOL_MAJOR, PROTOCOL_MINOR, CmdVel,
                                            Fault, Heartbeat, Hello, HelloAck, Message, Status,
                                            Telemetry, decode, encode)


class LinkState(enum.Enum):
    """Where the host is in opening the link."""

    DISCONNECTED = 0  # port closed or failing
    HANDSHAKING = 1   # port open, waiting for a HELLO_ACK (zero CMD_VEL sent after a loss)
    CONNECTED = 2     # handshake accepted, telemetry arriving and confirming it


@dataclass(frozen=True)
class LinkTiming:
    """Timing policy of the host side.

    Attributes:
        telemetry_timeout: no telemetry for this long (s) means the chair is gone, and a host
            loop that did not run for this long (a frozen driver) must assume the chair dropped
            the handshake: re-handshake in both cases.
        hello_period: HELLO repeat period while handshaking (s).
        heartbeat_period: HEARTBEAT period while the port is open (s).
        error_window: FAULT_PROTOCOL stays raised this long (s) after the last counted error.
    """

    telemetry_timeout: float = 0.5
    hello_period: float = 0.2
    heartbeat_period: float = 0.5
    error_window: float = 1.0


@dataclass(frozen=True)
class LinkSnapshot:
    """Consistent view of the link for status and diagnostics publishing."""

    state: LinkState
    faults: int                  # headchair_msgs/ChairState FAULT_* bits
    stats: ParserStats
    decode_errors: int
    seq_gaps: int
    reconnects: int
    commands_sent: int
    chair_version: Optional[Tuple[int, int]]
    last_error: str


# headchair_msgs/ChairState.FAULT_* values (kept numeric: the core never imports ROS messages).
FAULT_CMD_TIMEOUT, FAULT_LINK, FAULT_PROTOCOL, FAULT_MOTOR, FAULT_ESTOP, FAULT_VERSION = (
    1, 2, 4, 8, 16, 32)


class HostLink:
    """Host-side protocol endpoint. Not thread-safe: the serial worker serializes access."""

    def __init__(self, timing: LinkTiming = LinkTiming()) -> None:
        self.timing = timing
        self.state = LinkState.DISCONNECTED
        self._parser = FrameParser(CHAIR_TO_HOST)
        self._rx_seq = SequenceTracker()
        self._tx_seq = 0
        self._opened = False
        self._lost = False  # the link was CONNECTED on this port and lost it
        self._zero_sent = False
        self._last_hello = -math.inf
        self._last_heartbeat = -math.inf
        self._last_rx = -math.inf
        self._last_error_at = -math.inf
        self._errors_seen = 0
        self._version_refused = False
        self._last_tick = -math.inf
        self._telemetry: Optional[Telemetry] = None
        self.decode_errors = 0
        self.reconnects = 0
        self.commands_sent = 0
        self.chair_version: Optional[Tuple[int, int]] = None
        self.last_error = ''

    # -- events from the port -------------------------------------------------------------
    def on_open(self, now: float) -> None:
        """Port (re)opened: handshake again."""
        if self._opened:
            self.reconnects += 1
        self._opened = True
        self.state = LinkState.HANDSHAKING
        self._lost = False
        self._parser.reset()
        self._rx_seq.reset()
        self._zero_sent = False
        self._last_tick = now
        self._last_hello = -math.inf
        self._last_rx = now

    def on_close(self, reason: str) -> None:
        """Port closed or failed."""
        self.state = LinkState.DISCONNECTED
        self._telemetry = None
        self.last_error = reason

    def feed(self, data: bytes, now: float) -> List[Telemetry]:
        """Bytes read from the port; returns the telemetry frames they completed."""
        out: List[Telemetry] = []
        for frame in self._parser.feed(data):
            try:
                msg = decode(frame)
            except ProtocolError as exc:
                self.decode_errors += 1
                self.last_error = str(exc)
                continue
            self._last_rx = now
            if isinstance(msg, HelloAck):
                self._on_ack(msg)
            elif isinstance(msg, Telemetry) and self.state is LinkState.CONNECTED:
                self._rx_seq.update(frame.seq)
                self._telemetry = msg
                out.append(msg)
                if not msg.status & Status.HANDSHAKE_OK:
                    self._lose('the chair dropped the handshake')
        return out

    def _lose(self, reason: str) -> None:
        """CONNECTED no longer holds: handshake again, explicit zeros meanwhile."""
        self.state = LinkState.HANDSHAKING
        self._lost = True
        self._zero_sent = False
        self._last_hello = -math.inf
        self.last_error = reason

    def _on_ack(self, ack: HelloAck) -> None:
        self.chair_version = (ack.major, ack.minor)
        self._version_refused = not (ack.accepted and ack.major == PROTOCOL_MAJOR)
        if self._version_refused:
            self.last_error = (f'chair speaks protocol {ack.major}.{ack.minor}, host '
                               f'{PROTOCOL_MAJOR}.{PROTOCOL_MINOR}: refused')
        elif self.state is LinkState.HANDSHAKING:
            self.state = LinkState.CONNECTED
            self._rx_seq.reset()

    # -- what to send ------------------------------------------------------------------------
    def check(self, now: float) -> None:
        """Time-driven health rules; call before deciding what to send at ``now``."""
        stalled = now - self._last_tick
        self._last_tick = now
        if self.state is not LinkState.CONNECTED:
            return
        if stalled > self.timing.telemetry_timeout:
            self._lose(f'host loop stalled for {stalled:.2f} s: the chair has dropped the '
                       'handshake')
        elif now - self._last_rx > self.timing.telemetry_timeout:
            self._lose(f'no telemetry for {self.timing.telemetry_timeout:.2f} s')

    def tick(self, now: float, command: Tuple[float, float] = (0.0, 0.0)) -> bytes:
        """Frames to write at this command period (called at the fixed command rate).

        ``command`` is sent while CONNECTED (a zero first after every handshake); while
        handshaking after a loss every period carries an explicit zero, in case the chair still
        listens, and the HELLO that restores the link.
        """
        self.check(now)
        if self.state is LinkState.DISCONNECTED:
            return b''
        msgs: List[Message] = []
        if self.state is LinkState.HANDSHAKING:
            if self._lost:
                msgs.append(CmdVel(0.0, 0.0))
            if now - self._last_hello >= self.timing.hello_period:
                self._last_hello = now
                msgs.append(Hello())
        else:
            u, w = command if self._zero_sent else (0.0, 0.0)
            self._zero_sent = True
            msgs.append(CmdVel(u, w))
            self.commands_sent += 1
        if now - self._last_heartbeat >= self.timing.heartbeat_period:
            self._last_heartbeat = now
            msgs.append(Heartbeat())
        out = b''
        for msg in msgs:
            out += encode(msg, self._tx_seq)
            self._tx_seq = (self._tx_seq + 1) & 0xFF
        return out

    def stop_frame(self) -> bytes:
        """A zero CMD_VEL to write when the driver shuts down cleanly (empty if not connected)."""
        if self.state is not LinkState.CONNECTED:
            return b''
        frame = encode(CmdVel(0.0, 0.0), self._tx_seq)
        self._tx_seq = (self._tx_seq + 1) & 0xFF
        return frame

    # -- status ------------------------------------------------------------------------------
    def _error_total(self) -> int:
        s = self._parser.stats
        return s.crc_errors + s.malformed + self.decode_errors + self._rx_seq.gaps

    def snapshot(self, now: float) -> LinkSnapshot:
        """Current state, ChairState fault bits and counters."""
        total = self._error_total()
        if total != self._errors_seen:
            self._errors_seen, self._last_error_at = total, now
        faults = 0
        if self.state is not LinkState.CONNECTED:
            faults |= FAULT_LINK
        if self._version_refused:
            faults |= FAULT_VERSION
        if now - self._last_error_at <= self.timing.error_window:
            faults |= FAULT_PROTOCOL
        tm = self._telemetry
        if tm is not None:
            faults |= FAULT_CMD_TIMEOUT if tm.faults & Fault.CMD_TIMEOUT else 0
            faults |= FAULT_MOTOR if tm.faults & Fault.MOTOR else 0
            faults |= FAULT_ESTOP if tm.faults & Fault.ESTOP else 0
            faults |= FAULT_VERSION if tm.faults & Fault.VERSION else 0
        s = self._parser.stats
        return LinkSnapshot(self.state, faults, ParserStats(s.frames, s.bytes_skipped,
                                                            s.crc_errors, s.malformed),
                            self.decode_errors, self._rx_seq.gaps, self.reconnects,
                            self.commands_sent, self.chair_version, self.last_error)
