"""Host side of the chair link: handshake, command freshness, zero-first resume, error counters.

Pure state machine with no I/O and no clock of its own: the serial worker feeds it received bytes
and asks it, at the command rate, what to send. Times are monotonic seconds supplied by the caller.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

from headchair_driver.core.errors import ProtocolError
from headchair_driver.core.framing import FrameParser, ParserStats, SequenceTracker
from headchair_driver.core.messages import (CHAIR_TO_HOST, PROTOCOL_MAJOR, PROTOCOL_MINOR, CmdVel,
                                            Fault, Heartbeat, Hello, HelloAck, Message, Telemetry,
                                            decode, encode)


class LinkState(enum.Enum):
    """Where the host is in opening the link."""

    DISCONNECTED = 0  # port closed or failing
    HANDSHAKING = 1   # port open, waiting for a HELLO_ACK (or for telemetry to come back)
    CONNECTED = 2     # handshake accepted and telemetry arriving


@dataclass(frozen=True)
class LinkTiming:
    """Timing policy of the host side.

    Attributes:
        cmd_timeout: a /cmd_vel older than this (s) is replaced by zero (as diff_drive's
            cmd_vel_timeout).
        telemetry_timeout: no telemetry for this long (s) means the chair is gone: re-handshake.
        hello_period: HELLO repeat period while handshaking (s).
        heartbeat_period: HEARTBEAT period while the port is open (s).
        error_window: FAULT_PROTOCOL stays raised this long (s) after the last counted error.
    """

    cmd_timeout: float = 0.5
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
        self._cmd: Tuple[float, float] = (0.0, 0.0)
        self._cmd_at = -math.inf
        self._resume_after = math.inf
        self._zero_sent = False
        self._last_hello = -math.inf
        self._last_heartbeat = -math.inf
        self._last_rx = -math.inf
        self._last_error_at = -math.inf
        self._errors_seen = 0
        self._version_refused = False
        self.estop = False
        self._telemetry: Optional[Telemetry] = None
        self.decode_errors = 0
        self.reconnects = 0
        self.commands_sent = 0
        self.chair_version: Optional[Tuple[int, int]] = None
        self.last_error = ''

    # -- events from the port -------------------------------------------------------------
    def on_open(self, now: float) -> None:
        """Port (re)opened: handshake again, and forget every command received before now."""
        if self._resume_after != math.inf:
            self.reconnects += 1
        self.state = LinkState.HANDSHAKING
        self._parser.reset()
        self._rx_seq.reset()
        self._resume_after = now
        self._zero_sent = False
        self._last_hello = -math.inf
        self._last_rx = now

    def on_close(self, reason: str) -> None:
        """Port closed or failed."""
        self.state = LinkState.DISCONNECTED
        self._telemetry = None
        self.last_error = reason

    def set_command(self, u: float, omega: float, now: float) -> bool:
        """Latest /cmd_vel (m/s, rad/s) received at ``now``; non-finite values are refused."""
        if not (math.isfinite(u) and math.isfinite(omega)):
            return False
        self._cmd, self._cmd_at = (u, omega), now
        return True

    def set_estop(self, engaged: bool, now: float) -> None:
        """/headchair/estop: zero while engaged; after release only commands newer than it move."""
        if self.estop and not engaged:
            self._resume_after = max(self._resume_after, now)
        self.estop = engaged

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
        return out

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
    def command_at(self, now: float) -> Tuple[float, float]:
        """The velocity to send now: the latest command if fresh, else zero."""
        return self._cmd if self._fresh(now) else (0.0, 0.0)

    def _fresh(self, now: float) -> bool:
        return (not self.estop and self._cmd_at > self._resume_after
                and now - self._cmd_at <= self.timing.cmd_timeout)

    def tick(self, now: float) -> bytes:
        """Frames to write at this command period (called at the fixed command rate)."""
        if self.state is LinkState.DISCONNECTED:
            return b''
        if (self.state is LinkState.CONNECTED
                and now - self._last_rx > self.timing.telemetry_timeout):
            self.state = LinkState.HANDSHAKING
            self._zero_sent = False
            self._resume_after = now  # as after a reconnect: nothing from before is replayed
            self.last_error = f'no telemetry for {self.timing.telemetry_timeout:.2f} s'
        msgs: List[Message] = []
        if self.state is LinkState.HANDSHAKING:
            if now - self._last_hello >= self.timing.hello_period:
                self._last_hello = now
                msgs.append(Hello())
        else:
            u, w = self.command_at(now) if self._zero_sent else (0.0, 0.0)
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
        if not self._fresh(now):
            faults |= FAULT_CMD_TIMEOUT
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
