"""Typed payloads of the chair serial protocol and their fixed-point encodings (docs/chair.md).

Velocities travel as signed 16-bit integers: u in mm/s (1 LSB = 0.001 m/s) and omega in mrad/s
(1 LSB = 0.001 rad/s), little-endian, saturated at +/-32767 so an out-of-range command can never
wrap around into the opposite direction.
"""
from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass
from typing import Dict, Union

from headchair_driver.core.errors import ProtocolError
from headchair_driver.core.framing import Frame, encode_frame

PROTOCOL_MAJOR = 1
PROTOCOL_MINOR = 0
VELOCITY_SCALE = 1000.0  # LSB per m/s and per rad/s
_I16 = 32767


class FrameType(enum.IntEnum):
    """TYPE byte. Host to chair below 0x80, chair to host from 0x80."""

    HELLO = 0x01
    CMD_VEL = 0x02
    HEARTBEAT = 0x03
    HELLO_ACK = 0x81
    TELEMETRY = 0x82


class Status(enum.IntFlag):
    """TELEMETRY status byte."""

    NONE = 0
    HANDSHAKE_OK = 0x01   # a HELLO with a compatible major version was accepted
    CMD_ACTIVE = 0x02     # a CMD_VEL arrived within the last 100 ms and is being applied
    HOST_PRESENT = 0x04   # some valid frame arrived within the last 500 ms


class Fault(enum.IntFlag):
    """TELEMETRY fault byte (bits match headchair_msgs/ChairState FAULT_* shifted where noted)."""

    NONE = 0
    CMD_TIMEOUT = 0x01    # no fresh CMD_VEL: target held at zero
    MOTOR = 0x02          # motor or power-stage fault
    ESTOP = 0x04          # chair-side emergency stop pressed
    VERSION = 0x08        # HELLO major version not supported


@dataclass(frozen=True)
class Hello:
    """Host asks for the link to open, announcing its protocol version."""

    major: int = PROTOCOL_MAJOR
    minor: int = PROTOCOL_MINOR


@dataclass(frozen=True)
class HelloAck:
    """Chair answers a HELLO with its own version and whether it accepted the host's."""

    major: int
    minor: int
    accepted: bool


@dataclass(frozen=True)
class CmdVel:
    """Velocity target u_ref^d (m/s), omega_ref^d (rad/s) for the chair's velocity loop."""

    u: float
    omega: float


@dataclass(frozen=True)
class Heartbeat:
    """Host keep-alive; keeps HOST_PRESENT set but never sustains motion."""


@dataclass(frozen=True)
class Telemetry:
    """Measured u (m/s), omega (rad/s), status, faults and the SEQ of the last CMD_VEL applied."""

    u: float
    omega: float
    status: Status
    faults: Fault
    last_cmd_seq: int


Message = Union[Hello, HelloAck, CmdVel, Heartbeat, Telemetry]

_FORMATS: Dict[FrameType, str] = {
    FrameType.HELLO: '<BB',
    FrameType.CMD_VEL: '<hh',
    FrameType.HEARTBEAT: '<',
    FrameType.HELLO_ACK: '<BBB',
    FrameType.TELEMETRY: '<hhBBB',
}
#: Payload length of every frame type, for FrameParser.
PAYLOAD_LENGTHS: Dict[int, int] = {int(t): struct.calcsize(f) for t, f in _FORMATS.items()}
HOST_TO_CHAIR = {t: n for t, n in PAYLOAD_LENGTHS.items() if t < 0x80}
CHAIR_TO_HOST = {t: n for t, n in PAYLOAD_LENGTHS.items() if t >= 0x80}


def to_fixed(value: float) -> int:
    """Velocity (SI) to its int16 wire value, saturating; NaN/inf are refused."""
    if not math.isfinite(value):
        raise ValueError(f'velocity must be finite, got {value}')
    return max(-_I16, min(_I16, int(round(value * VELOCITY_SCALE))))


def from_fixed(raw: int) -> float:
    """int16 wire value to velocity (SI)."""
    return raw / VELOCITY_SCALE


def encode(msg: Message, seq: int) -> bytes:
    """Complete frame for ``msg`` with sequence number ``seq`` (0..255)."""
    if isinstance(msg, Hello):
        ftype, fields = FrameType.HELLO, (msg.major, msg.minor)
    elif isinstance(msg, CmdVel):
        ftype, fields = FrameType.CMD_VEL, (to_fixed(msg.u), to_fixed(msg.omega))
    elif isinstance(msg, Heartbeat):
        ftype, fields = FrameType.HEARTBEAT, ()
    elif isinstance(msg, HelloAck):
        ftype, fields = FrameType.HELLO_ACK, (msg.major, msg.minor, int(msg.accepted))
    elif isinstance(msg, Telemetry):
        ftype, fields = FrameType.TELEMETRY, (to_fixed(msg.u), to_fixed(msg.omega),
                                              int(msg.status), int(msg.faults), msg.last_cmd_seq)
    else:
        raise TypeError(f'not a protocol message: {msg!r}')
    return encode_frame(int(ftype), seq, struct.pack(_FORMATS[ftype], *fields))


def decode(frame: Frame) -> Message:
    """Typed message of a CRC-checked frame; ProtocolError for unknown types or bad lengths."""
    try:
        ftype = FrameType(frame.ftype)
        fields = struct.unpack(_FORMATS[ftype], frame.payload)
    except (ValueError, struct.error) as exc:
        raise ProtocolError(f'cannot decode frame type 0x{frame.ftype:02x} with '
                            f'{len(frame.payload)} payload bytes: {exc}') from None
    if ftype is FrameType.HELLO:
        return Hello(*fields)
    if ftype is FrameType.CMD_VEL:
        return CmdVel(from_fixed(fields[0]), from_fixed(fields[1]))
    if ftype is FrameType.HEARTBEAT:
        return Heartbeat()
    if ftype is FrameType.HELLO_ACK:
        return HelloAck(fields[0], fields[1], bool(fields[2]))
    return Telemetry(from_fixed(fields[0]), from_fixed(fields[1]), Status(fields[2]),
                     Fault(fields[3]), fields[4])
