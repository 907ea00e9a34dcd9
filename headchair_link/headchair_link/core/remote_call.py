"""A service call that crosses the link: the chair computer asks, the vision computer answers.

Only vision's neutral calibration crosses, in the angles split (vision_node runs next to the
camera, but the helper's keys, the panel and auto-enable run at the chair). The request and the
answer are signed frames like every other; this module only matches answers to requests.
"""
from __future__ import annotations

import itertools
import struct
import threading
from typing import Dict, Optional, Tuple

__all__ = ['CALIBRATE_REQUEST', 'CALIBRATE_ANSWER', 'PendingCalls', 'encode_answer',
           'decode_answer', 'encode_request', 'decode_request']

CALIBRATE_REQUEST = 'headchair/vision/calibrate'
CALIBRATE_ANSWER = 'headchair/vision/calibrate/answer'
_ID = struct.Struct('>Q')
_ANSWER = struct.Struct('>Q?')


def encode_request(call_id: int) -> bytes:
    """The payload of a request: its id."""
    return _ID.pack(call_id)


def decode_request(payload: bytes) -> int:
    """The id of a request payload; ValueError if it is not one."""
    if len(payload) != _ID.size:
        raise ValueError(f'a request is {_ID.size} bytes, got {len(payload)}')
    return _ID.unpack(payload)[0]


def encode_answer(call_id: int, success: bool, message: str) -> bytes:
    """The payload of an answer: the request's id, success, the service's message."""
    return _ANSWER.pack(call_id, success) + message.encode()


def decode_answer(payload: bytes) -> Tuple[int, bool, str]:
    """(id, success, message) of an answer payload; ValueError if it is not one."""
    if len(payload) < _ANSWER.size:
        raise ValueError(f'an answer is at least {_ANSWER.size} bytes, got {len(payload)}')
    call_id, ok = _ANSWER.unpack_from(payload)
    return call_id, ok, payload[_ANSWER.size:].decode(errors='replace')


class PendingCalls:
    """Requests waiting for their answer (any thread may answer, the caller waits)."""

    def __init__(self) -> None:
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._waiting: Dict[int, Tuple[threading.Event, list]] = {}

    def new(self) -> int:
        """Register a request; returns its id."""
        with self._lock:
            call_id = next(self._ids)
            self._waiting[call_id] = (threading.Event(), [])
        return call_id

    def answer(self, payload: bytes) -> bool:
        """Deliver an answer; False when no request waits for it (late, or never asked)."""
        call_id, ok, message = decode_answer(payload)
        with self._lock:
            entry = self._waiting.get(call_id)
        if entry is None:
            return False
        entry[1].append((ok, message))
        entry[0].set()
        return True

    def wait(self, call_id: int, timeout_s: float) -> Optional[Tuple[bool, str]]:
        """The (success, message) of a request, or None after ``timeout_s``; forgets it."""
        with self._lock:
            event, box = self._waiting[call_id]
        event.wait(timeout_s)
        with self._lock:
            self._waiting.pop(call_id, None)
        return box[0] if box else None
