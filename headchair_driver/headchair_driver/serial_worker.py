"""The one thread that touches the serial port, so the ROS executor never waits on I/O.

It opens the port (retrying with exponential back-off while it is missing or failing), reads
with short timeouts, feeds HostLink, and at the fixed command rate writes what HostLink frames
around the velocity CommandGuard allows (the guard sees the link as healthy only while CONNECTED,
so every reconnection restarts its ramp from zero and needs a fresh gate activation).
Every port error - unplugged adapter, pty whose peer died, write timeout - closes the port and
starts the back-off; nothing raised by pyserial leaves this thread.
"""
from __future__ import annotations

import contextlib
import dataclasses
import select
import threading
import time
from typing import Callable, Iterator, Optional

import serial

from headchair_driver.core import (CommandGuard, GuardConfig, HostLink, LinkSnapshot, LinkState,
                                   Telemetry)
from headchair_driver.core.command_guard import FAULT_NOT_ARMED

_DEFAULT_GUARD = GuardConfig()
TelemetryCallback = Callable[[Telemetry, float, LinkSnapshot], None]
EventCallback = Callable[[str, str], None]  # (severity 'info'|'warn'|'error', text)


class SerialWorker:
    """Runs HostLink and CommandGuard over a pyserial port on a daemon thread.

    Every access to either is locked.

    ``clock`` gives the guard's time (seconds on the ROS clock the gate stamps with); the link's
    own timing uses the monotonic clock.
    """

    def __init__(self, port: str, baud: int, link: HostLink, rate_hz: float,
                 on_telemetry: TelemetryCallback, on_event: EventCallback,
                 backoff: tuple = (0.1, 2.0), guard: Optional[CommandGuard] = None,
                 clock: Callable[[], float] = time.time) -> None:
        if not 1.0 <= rate_hz <= 200.0:
            raise ValueError(f'command rate must be in [1, 200] Hz, got {rate_hz}')
        self.port, self.baud, self.period = port, baud, 1.0 / rate_hz
        self.link = link
        self._guard = guard if guard is not None else CommandGuard(_DEFAULT_GUARD, clock())
        self._clock = clock
        self.lock = threading.Lock()
        self._on_telemetry, self._on_event = on_telemetry, on_event
        self._backoff_min, self._backoff_max = backoff
        self._stop = threading.Event()
        self._reached_connected = False
        self._thread = threading.Thread(target=self._run, name='headchair_serial', daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread; a connected link gets a final zero CMD_VEL first."""
        self._stop.set()
        self._thread.join(timeout=2.0)

    @contextlib.contextmanager
    def guard(self) -> Iterator[CommandGuard]:
        """The command guard, locked against the serial thread for the ``with`` block."""
        with self.lock:
            yield self._guard

    def snapshot(self) -> LinkSnapshot:
        """Link state and counters; the fault bits include the guard's (FAULT_NOT_ARMED)."""
        with self.lock:
            return self._snapshot(time.monotonic())

    def _snapshot(self, now: float) -> LinkSnapshot:
        snap = self.link.snapshot(now)
        faults = snap.faults | self._guard.last.faults
        if snap.state is not LinkState.CONNECTED:
            faults |= FAULT_NOT_ARMED
        return dataclasses.replace(snap, faults=faults)

    def _run(self) -> None:
        backoff = self._backoff_min
        while not self._stop.is_set():
            try:
                # exclusive: flock the device, so a second driver (or a stray terminal program
                # using flock) cannot interleave its frames with ours.
                ser = serial.Serial(self.port, self.baud, timeout=0, write_timeout=0.1,
                                    exclusive=True)
            except (serial.SerialException, OSError, ValueError) as exc:
                with self.lock:
                    self.link.on_close(f'cannot open {self.port}: {exc}')
                self._on_event('warn', f'cannot open {self.port}: {exc}; retry in {backoff:.1f} s')
                self._stop.wait(backoff)
                backoff = min(2.0 * backoff, self._backoff_max)
                continue
            self._on_event('info', f'opened {self.port} at {self.baud} baud')
            self._reached_connected = False
            try:
                self._serve(ser)
            except (serial.SerialException, OSError) as exc:
                with self.lock:
                    self.link.on_close(str(exc))
                self._on_event('error', f'serial link {self.port} lost: {exc}')
            except Exception as exc:  # noqa: BLE001 - last resort: the link thread must not die
                with self.lock:
                    self.link.on_close(f'internal error: {exc!r}')
                self._on_event('error', f'serial worker error, reopening {self.port}: {exc!r}')
            finally:
                try:
                    ser.close()
                except (serial.SerialException, OSError):
                    pass
            # A link that reached CONNECTED starts the back-off over; a port that opens and fails
            # before any handshake (a flapping adapter) keeps doubling it.
            backoff = (self._backoff_min if self._reached_connected
                       else min(2.0 * backoff, self._backoff_max))
            if not self._stop.is_set():
                self._stop.wait(backoff)
        with self.lock:
            self.link.on_close('driver stopped')

    def _serve(self, ser: serial.Serial) -> None:
        """Read/write until an error or stop; raises on any port failure."""
        ser.reset_input_buffer()  # telemetry queued while nobody listened is stale
        with self.lock:
            self.link.on_open(time.monotonic())
        next_tx = time.monotonic()
        state = LinkState.HANDSHAKING
        while not self._stop.is_set():
            wait = max(0.0, min(self.period, next_tx - time.monotonic()))
            # select, not pyserial's own timeout: changing ser.timeout re-runs tcsetattr each time.
            readable, _, _ = select.select([ser.fileno()], [], [], wait)
            data = ser.read(ser.in_waiting or 1) if readable else b''
            now = time.monotonic()
            if data:
                with self.lock:
                    self.link.check(now)  # bytes read after a stall (SIGSTOP) are not trusted
                    telemetry = self.link.feed(data, now)
                    # A freeze between reading the clock and here: the frames are old news.
                    self.link.check(time.monotonic())
                    if self.link.state is not LinkState.CONNECTED:
                        telemetry = []
                    snap = self._snapshot(now) if telemetry else None
                for t in telemetry:
                    self._on_telemetry(t, now, snap)  # type: ignore[arg-type]
            if now >= next_tx:
                with self.lock:
                    self.link.check(now)
                    healthy = self.link.state is LinkState.CONNECTED
                    cmd = self._guard.step(self._clock(), healthy)
                    out = self.link.tick(now, (cmd.u, cmd.omega))
                    new_state = self.link.state
                if out:
                    ser.write(out)
                next_tx = max(next_tx + self.period, now)
                if new_state is LinkState.CONNECTED:
                    self._reached_connected = True
                if new_state is not state:
                    why = '' if new_state is LinkState.CONNECTED else f': {self.link.last_error}'
                    self._on_event('info' if new_state is LinkState.CONNECTED else 'warn',
                                   f'link {state.name} -> {new_state.name}{why}')
                    state = new_state
        with self.lock:
            out = self.link.stop_frame()
        if out:
            ser.write(out)
