"""Reading a bag back for replay: message order, pacing, and moving header stamps to "now".

Why restamp: every node downstream of the camera measures staleness and latency from
header.stamp against its clock, so frames stamped an hour ago would be rejected as stale. The
shift is applied to the raw CDR (a std_msgs/Header first field puts the stamp at byte 4), which
keeps replay free of deserialization and exact for every other byte.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Sequence, Union

from rosbags.interfaces import Qos
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from .errors import ExperimentError
from .typestore import build_typestore, header_first

__all__ = ['NOT_REPLAYED', 'BagTopic', 'ReplayItem', 'ReplaySource', 'header_stamp_ns',
           'shift_header_stamp']

_NS = 1_000_000_000
# Topics a whole-bag replay leaves out: every live node publishes its own.
NOT_REPLAYED = ('/rosout', '/parameter_events')


def _stamp_format(data: bytes) -> str:
    if len(data) < 12:
        raise ExperimentError(f'CDR message of {len(data)} bytes has no header stamp')
    return '<iI' if data[1] == 1 else '>iI'


def header_stamp_ns(data: bytes) -> int:
    """header.stamp (ns) of the CDR of a Header-first message, without deserializing the rest."""
    sec, nsec = struct.unpack_from(_stamp_format(data), data, 4)
    return sec * _NS + nsec


def shift_header_stamp(data: bytes, offset_ns: int) -> bytes:
    """Return CDR ``data`` of a Header-first message with header.stamp moved by ``offset_ns``."""
    fmt = _stamp_format(data)
    total = header_stamp_ns(data) + offset_ns
    if total < 0:
        raise ExperimentError('shifted stamp would be negative')
    out = bytearray(data)
    struct.pack_into(fmt, out, 4, total // _NS, total % _NS)
    return bytes(out)


@dataclass(frozen=True)
class BagTopic:
    """One recorded topic: name, type, message count, QoS offered when recorded."""

    name: str
    msgtype: str
    count: int
    qos: Optional[Qos]
    stamped: bool


@dataclass(frozen=True)
class ReplayItem:
    """One message to publish ``offset_ns`` after the start of the (selected) recording."""

    offset_ns: int
    topic: str
    data: bytes


class ReplaySource:
    """The selected topics of a bag, read in receive-time order.

    Args:
        path: rosbag2 folder (any storage rosbags reads).
        topics: names to replay; None or empty means all but NOT_REPLAYED.
    """

    def __init__(self, path: Union[str, Path], topics: Optional[Sequence[str]] = None) -> None:
        self.path = Path(path)
        try:
            with Reader(self.path) as reader:
                self.topics = self._select(list(reader.connections), topics)
                # Time zero is the first selected message, not the bag's start: a recording
                # begins with what the graph logged while starting (the recorder runs first),
                # seconds before the first frame, and a replay that slept through that every
                # time would run past a --duration meant for the frames.
                first = next(iter(reader.messages(connections=[
                    c for c in reader.connections if c.topic in self.topics])), None)
        except (ReaderError, OSError) as exc:
            raise ExperimentError(f'cannot read bag {self.path}: {exc}') from None
        if first is None:
            raise ExperimentError(f'{self.path}: no message on {", ".join(sorted(self.topics))}')
        self.start_ns = int(first[1])

    def _select(self, conns: list, topics: Optional[Sequence[str]]) -> Dict[str, BagTopic]:
        """The wanted connections as BagTopics; ExperimentError naming a topic the bag lacks."""
        store = build_typestore()
        names = {c.topic for c in conns}
        missing = sorted(set(topics or ()) - names)
        if missing:
            raise ExperimentError(f'{self.path} has no topic {", ".join(missing)} '
                                  f'(it has {", ".join(sorted(names))})')
        wanted = set(topics) if topics else names - set(NOT_REPLAYED)
        selected: Dict[str, BagTopic] = {}
        for c in conns:
            if c.topic not in wanted:
                continue
            profiles: List[Qos] = list(getattr(c.ext, 'offered_qos_profiles', []) or [])
            if c.msgtype not in store.fielddefs:
                store.register(_types_from_connection(c))
            selected[c.topic] = BagTopic(c.topic, c.msgtype, c.msgcount,
                                         profiles[0] if profiles else None,
                                         header_first(store, c.msgtype))
        return selected

    def items(self) -> Iterator[ReplayItem]:
        """Every selected message, with its offset from the first selected one."""
        with Reader(self.path) as reader:
            conns = [c for c in reader.connections if c.topic in self.topics]
            for conn, stamp, data in reader.messages(connections=conns):
                yield ReplayItem(stamp - self.start_ns, conn.topic, bytes(data))


def _types_from_connection(conn: object) -> dict:
    """Definitions embedded in the bag, for types this machine has no .msg for."""
    from rosbags.typesys import get_types_from_idl, get_types_from_msg
    msgdef = conn.msgdef  # type: ignore[attr-defined]
    text, msgtype = msgdef.data, conn.msgtype  # type: ignore[attr-defined]
    if msgdef.format.name == 'IDL':
        return get_types_from_idl(text)
    return get_types_from_msg(text, msgtype)
