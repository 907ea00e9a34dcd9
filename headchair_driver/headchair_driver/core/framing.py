"""Byte-level framing of the chair serial protocol: CRC-16, frame encoding, resynchronizing parser.

Frame layout (all multi-byte fields little-endian; spec in docs/chair.md):

    0xAA 0x55 | LEN (1) | TYPE (1) | SEQ (1) | PAYLOAD (LEN bytes) | CRC16 (2, little-endian)

The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor) over
LEN, TYPE, SEQ and PAYLOAD. The parser knows the payload length of every frame type, so a
corrupted header is rejected on its fifth byte instead of stalling the stream for a long payload.
"""
from __future__ import annotations

import binascii
from dataclasses import dataclass
from typing import List, Mapping

SYNC = b'\xaa\x55'
HEADER_LEN = 5  # sync (2) + len + type + seq
CRC_LEN = 2
MAX_PAYLOAD = 32


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value: 0x29B1 for the bytes b'123456789')."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(ftype: int, seq: int, payload: bytes = b'') -> bytes:
    """One complete frame, ready to write to the port."""
    if not 0 <= ftype <= 0xFF or not 0 <= seq <= 0xFF:
        raise ValueError(f'type and seq are one byte each, got type={ftype} seq={seq}')
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f'payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}')
    body = bytes((len(payload), ftype, seq)) + payload
    return SYNC + body + crc16(body).to_bytes(2, 'little')


@dataclass(frozen=True)
class Frame:
    """A frame whose header and CRC checked out; the payload is not decoded yet."""

    ftype: int
    seq: int
    payload: bytes


@dataclass
class ParserStats:
    """Cumulative counters of everything the parser rejected or accepted.

    Attributes:
        frames: valid frames returned.
        bytes_skipped: bytes that were not part of any valid frame (noise, partial or bad frames).
        crc_errors: complete frames whose CRC did not match.
        malformed: headers with an unknown type or a length that type cannot have.
    """

    frames: int = 0
    bytes_skipped: int = 0
    crc_errors: int = 0
    malformed: int = 0


class FrameParser:
    """Incremental parser: bytes in, valid frames out, any garbage skipped and counted.

    Resynchronization: on any rejection exactly one byte (the first sync byte) is dropped and the
    search restarts, so a genuine frame starting inside a rejected one is never lost.
    """

    def __init__(self, lengths: Mapping[int, int]) -> None:
        """Args: lengths: payload length (bytes) of every frame type this end accepts."""
        bad = {t: n for t, n in lengths.items() if not (0 <= t <= 0xFF and 0 <= n <= MAX_PAYLOAD)}
        if bad:
            raise ValueError(f'invalid type/length entries: {bad}')
        self._lengths = dict(lengths)
        self._buf = bytearray()
        self.stats = ParserStats()

    @property
    def pending(self) -> int:
        """Bytes held waiting for the rest of a possible frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes (after the port was closed); counters are kept."""
        self._buf.clear()

    def feed(self, data: bytes) -> List[Frame]:
        """Consume ``data`` and return every frame completed by it, in stream order."""
        self._buf += data
        buf = self._buf
        out: List[Frame] = []
        while True:
            start = buf.find(SYNC)
            if start < 0:
                # Keep a trailing 0xAA: it may be the first half of a sync split across reads.
                keep = 1 if buf[-1:] == SYNC[:1] else 0
                self.stats.bytes_skipped += len(buf) - keep
                del buf[:len(buf) - keep]
                return out
            if start:
                self.stats.bytes_skipped += start
                del buf[:start]
            if len(buf) < HEADER_LEN:
                return out
            length, ftype = buf[2], buf[3]
            if self._lengths.get(ftype) != length:
                self._reject()
                self.stats.malformed += 1
                continue
            total = HEADER_LEN + length + CRC_LEN
            if len(buf) < total:
                return out
            body = bytes(buf[2:HEADER_LEN + length])
            if crc16(body) != int.from_bytes(buf[total - CRC_LEN:total], 'little'):
                self._reject()
                self.stats.crc_errors += 1
                continue
            out.append(Frame(ftype, buf[4], bytes(buf[HEADER_LEN:HEADER_LEN + length])))
            self.stats.frames += 1
            del buf[:total]

    def _reject(self) -> None:
        del self._buf[:1]
        self.stats.bytes_skipped += 1


class SequenceTracker:
    """Counts frames lost in transit from the 8-bit sequence numbers of one direction."""

    def __init__(self) -> None:
        self._last: int | None = None
        self.gaps = 0

    def reset(self) -> None:
        """Next frame starts a new sequence (after a reconnect or handshake)."""
        self._last = None

    def update(self, seq: int) -> int:
        """Record ``seq``; return how many frames were missing before it (0 when in order)."""
        missing = 0 if self._last is None else (seq - self._last - 1) & 0xFF
        self._last = seq
        self.gaps += missing
        return missing
