"""A rosbag2 MCAP writer fed from any thread, writing on its own thread.

Why a thread: a 640x480 frame is 0.9 MB and the DDS reader keeps only a few of them (the camera
publishes KEEP_LAST 5), so a subscription callback that waited on the disk would make the
publisher overwrite frames before they are delivered. Callbacks only enqueue; this class
does every rosbags call on one writer thread, in arrival order, and close() drains the queue
before the bag is finalized, so nothing that was received is lost on a clean shutdown.
"""
from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple, Union

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from .errors import ExperimentError
from .typestore import ensure_type

__all__ = ['BagRecorder', 'RecorderStats']


@dataclass
class RecorderStats:
    """Counts so far: messages received (enqueued) and written, per topic; bytes waiting."""

    received: Dict[str, int] = field(default_factory=dict)
    written: Dict[str, int] = field(default_factory=dict)
    pending_bytes: int = 0


@dataclass(frozen=True)
class _NewTopic:
    topic: str
    msgtype: str
    msgdef: str
    rihs01: str
    qos: Tuple[Qos, ...]


_Item = Union[_NewTopic, Tuple[str, bytes, int], None]


class BagRecorder:
    """Record serialized (CDR) messages into a new rosbag2 folder with MCAP storage.

    Use as a context manager, or call open() and close(). ``add_topic`` and ``write`` are safe
    to call from any thread; an error on the writer thread is re-raised by the next call.
    """

    def __init__(self, path: Union[str, Path], store: Typestore, version: int = 9) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise ExperimentError(f'{self.path} exists already: choose a new bag folder')
        if version not in (8, 9):
            raise ExperimentError(f'rosbag2 version {version} not supported (8 or 9)')
        self._store = store
        self._version = version
        self._queue: 'queue.SimpleQueue[_Item]' = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._stats = RecorderStats()
        self._topics: Dict[str, str] = {}
        self._thread: Optional[threading.Thread] = None
        self._error: Optional[BaseException] = None
        self._closed = False

    def __enter__(self) -> 'BagRecorder':
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def topics(self) -> Dict[str, str]:
        """Topic -> message type of every topic added so far."""
        with self._lock:
            return dict(self._topics)

    def stats(self) -> RecorderStats:
        """A snapshot of the counters."""
        with self._lock:
            return RecorderStats(dict(self._stats.received), dict(self._stats.written),
                                 self._stats.pending_bytes)

    def open(self) -> None:
        """Create the bag folder and start the writer thread."""
        writer = Writer(self.path, version=self._version,  # type: ignore[arg-type]
                        storage_plugin=StoragePlugin.MCAP)
        writer.open()
        self._thread = threading.Thread(target=self._run, args=(writer,),
                                        name='bag-writer', daemon=True)
        self._thread.start()

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Declare a topic before its first message; the definition is embedded in the bag."""
        self._check()
        with self._lock:
            known = self._topics.get(topic)
            if known is not None:
                if known != msgtype:
                    raise ExperimentError(f'{topic} already recorded as {known}, not {msgtype}')
                return
            ensure_type(self._store, msgtype)
            msgdef, _ = self._store.generate_msgdef(msgtype, ros_version=2)
            rihs01 = self._store.hash_rihs01(msgtype)
            self._topics[topic] = msgtype
            self._stats.received[topic] = 0
            self._stats.written[topic] = 0
        self._queue.put(_NewTopic(topic, msgtype, msgdef, rihs01, tuple(qos)))

    def write(self, topic: str, data: bytes, receive_ns: int) -> None:
        """Queue one serialized message received at ``receive_ns`` (ns since the epoch)."""
        self._check()
        with self._lock:
            if topic not in self._topics:
                raise ExperimentError(f'write to {topic} before add_topic')
            self._stats.received[topic] += 1
            self._stats.pending_bytes += len(data)
        self._queue.put((topic, data, receive_ns))

    def close(self) -> None:
        """Write everything queued, finalize the bag and stop the thread (idempotent)."""
        if self._closed or self._thread is None:
            self._closed = True
            return
        self._closed = True
        self._queue.put(None)
        self._thread.join()
        if self._error is not None:
            raise ExperimentError(f'writing {self.path} failed: {self._error}') from self._error

    def _check(self) -> None:
        if self._thread is None or self._closed:
            raise ExperimentError(f'bag {self.path} is not open')
        if self._error is not None:
            raise ExperimentError(f'writing {self.path} failed: {self._error}') from self._error

    def _run(self, writer: Writer) -> None:
        connections = {}
        try:
            while True:
                item = self._queue.get()
                if item is None:
                    break
                if isinstance(item, _NewTopic):
                    connections[item.topic] = writer.add_connection(
                        item.topic, item.msgtype, msgdef=item.msgdef, rihs01=item.rihs01,
                        offered_qos_profiles=list(item.qos))
                    continue
                topic, data, stamp = item
                writer.write(connections[topic], stamp, data)
                with self._lock:
                    self._stats.written[topic] += 1
                    self._stats.pending_bytes -= len(data)
        except Exception as exc:  # surfaced to the caller by _check()/close()
            self._error = exc
        finally:
            writer.close()
