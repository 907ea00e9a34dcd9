"""The signed frame that carries one ROS message across the link.

Layout (big-endian): magic ``HCL1`` | key id (8 B) | session (8 B) | sequence (8 B) |
sender wall clock (ns, 8 B) | channel length (2 B) | channel (UTF-8) | payload (CDR) |
HMAC-SHA256 over everything before it (32 B). The key id (first 8 bytes of SHA-256 of the key)
only names the key in diagnostics, so a receiver can tell "paired with another computer" from
"tampered with"; it proves nothing, the MAC does.
"""
from __future__ import annotations

import dataclasses
import hashlib
import hmac
import struct

MAGIC = b'HCL1'
MAC_LEN = 32
_HEAD = struct.Struct('>4s8sQQqH')
MIN_LEN = _HEAD.size + MAC_LEN


class FrameError(ValueError):
    """A frame that is not a headchair link frame at all (no magic, truncated)."""


class BadSignature(FrameError):
    """A well-formed frame whose MAC does not verify with this installation's key."""


def key_id(key: bytes) -> bytes:
    """Public 8-byte name of a key (for diagnostics; not a secret, not an authenticator)."""
    return hashlib.sha256(key).digest()[:8]


@dataclasses.dataclass(frozen=True)
class Frame:
    """One message as it crossed the link, after its MAC verified."""

    session: int
    sequence: int
    stamp_ns: int
    channel: str
    payload: bytes


def sign(key: bytes, frame: Frame) -> bytes:
    """Serialize ``frame`` and append its HMAC-SHA256 under ``key``."""
    name = frame.channel.encode()
    body = _HEAD.pack(MAGIC, key_id(key), frame.session, frame.sequence, frame.stamp_ns,
                      len(name)) + name + frame.payload
    return body + hmac.new(key, body, hashlib.sha256).digest()


def verify(key: bytes, data: bytes) -> Frame:
    """Parse and authenticate ``data``; FrameError if unsigned/malformed, BadSignature if forged.

    The MAC is compared in constant time and checked before any field is trusted.
    """
    if len(data) < MIN_LEN or data[:4] != MAGIC:
        raise FrameError(f'not a signed headchair frame ({len(data)} bytes)')
    body, mac = data[:-MAC_LEN], data[-MAC_LEN:]
    _, kid, session, sequence, stamp_ns, n = _HEAD.unpack_from(body)
    if _HEAD.size + n > len(body):
        raise FrameError('truncated frame: channel name past the end')
    if not hmac.compare_digest(mac, hmac.new(key, body, hashlib.sha256).digest()):
        other = '' if kid == key_id(key) else f' (signed with key {kid.hex()}, not ours)'
        raise BadSignature(f'MAC does not verify{other}')
    try:
        channel = body[_HEAD.size:_HEAD.size + n].decode()
    except UnicodeDecodeError as exc:
        raise FrameError(f'channel name is not UTF-8: {exc}') from None
    return Frame(session, sequence, stamp_ns, channel, bytes(body[_HEAD.size + n:]))
