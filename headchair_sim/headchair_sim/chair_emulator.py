"""chair_emulator: a wheelchair's firmware behind a real pseudo-terminal.

Run it, point driver_node's ``port`` at the printed path (or at ``--link``), and the whole graph
drives the paper's chair model through a real serial line. Prints one line
``READY <pty path> [<link path>]`` on stdout once the port accepts a host. SIGUSR1 presses or
releases the chair's own emergency stop (ESTOP fault, target zero); SIGTERM/SIGINT end it. The
signal handlers only queue the request and wake the loop through a self-pipe: a handler runs on
the main thread between two bytecodes, possibly while the loop holds its lock, so taking the lock
there would deadlock the chair exactly when someone presses its stop.

The host may close and reopen the port at will: with no peer, reads on the pty master fail with
EIO; that is treated as "host gone" (neutral, new handshake needed), never as an error.

Fault injection and measurement for whole-chain tests: SIGUSR2 cuts the line for
``--cut-seconds`` (every byte lost both ways, as a broken cable); ``--trace FILE`` writes one
line per event, stamped with CLOCK_MONOTONIC (system-wide, so other processes compare directly):
``<t> cmd <u> <omega>`` per applied CMD_VEL, ``<t> target <u> <omega>`` per change of the
velocity target, ``<t> handshake`` per accepted HELLO. The process asks for SCHED_FIFO where
permitted (see _realtime; ``--no-realtime`` opts out), as firmware runs on its own controller.
"""
from __future__ import annotations

import argparse
import collections
import errno
import math
import os
import select
import signal
import sys
import threading
import time
import tty
from typing import List, Optional, Sequence, TextIO, Tuple

from headchair_driver.core import Fault
from headchair_sim.core.chair_firmware import ChairFirmware, FirmwareConfig
from headchair_sim.core.dynamics import ChairParams

_LOOP = 0.004       # s; watchdog and model granularity (keeps neutral within 100 ms)
_ABSENT_POLL = 0.02  # s; how often to look for a host while none has the port open
_RT_PRIORITY = 10    # SCHED_FIFO priority: above every normal process, below kernel threads


class ChairEmulator:
    """Owns the pty and runs the firmware loop (in the calling thread, or via start())."""

    def __init__(self, firmware: Optional[ChairFirmware] = None, telemetry_rate: float = 50.0,
                 link: Optional[str] = None, trace: Optional[TextIO] = None) -> None:
        if not 1.0 <= telemetry_rate <= 500.0:
            raise ValueError(f'telemetry_rate must be in [1, 500] Hz, got {telemetry_rate}')
        self.firmware = firmware or ChairFirmware()
        self.period = 1.0 / telemetry_rate
        self._master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no CR/LF translation: the link is binary
        self.path = os.ttyname(slave)
        os.close(slave)    # hold only the master, so a host hanging up shows as EIO
        os.set_blocking(self._master, False)
        self.link = link
        if link:
            tmp = f'{link}.{os.getpid()}.tmp'
            os.symlink(self.path, tmp)
            os.replace(tmp, link)
        self.host_present = False
        self.dropped_writes = 0
        self._cut_until = -math.inf
        self._closed = False
        self.cut_seconds = 2.0  # SIGUSR2 (request 'cut')
        self._trace = trace
        self._traced = (0, -math.inf)  # (commands, handshake_at) already written
        #: (monotonic time, target) at every change of the applied velocity target.
        self.target_history: List[Tuple[float, Tuple[float, float]]] = [
            (time.monotonic(), (0.0, 0.0))]
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._requests: collections.deque = collections.deque()  # from signal handlers
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._thread: Optional[threading.Thread] = None

    # -- lifetime ------------------------------------------------------------------------------
    def start(self) -> 'ChairEmulator':
        """Run the loop on a daemon thread (in-process tests)."""
        self._thread = threading.Thread(target=self.run, name='chair_emulator', daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._wake()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def close(self) -> None:
        """Stop, close the pty and remove the link if it still points at it (once)."""
        if self._closed:
            return
        self._closed = True
        self.stop()
        if self.link and os.path.islink(self.link) and os.readlink(self.link) == self.path:
            os.unlink(self.link)
        for fd in (self._master, self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> 'ChairEmulator':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- loop ----------------------------------------------------------------------------------
    def run(self) -> None:
        next_tx = time.monotonic()
        while not self._stop.is_set():
            self._serve_requests()
            now = time.monotonic()
            data = self._read()
            cut = now < self._cut_until
            if cut:
                data = b''
            with self.lock:
                reply = self.firmware.feed(data, now) if data else b''
                if not self.host_present:
                    self.firmware.host_lost()
                self.firmware.advance(now)
                self._record_target(now)
                if self._trace is not None:
                    self._write_trace(now)
                if self.host_present and now >= next_tx:
                    reply += self.firmware.telemetry(now)
                    next_tx += self.period
                    if next_tx <= now:  # fell behind (host was away): no burst to catch up
                        next_tx = now + self.period
                if reply and not cut:
                    self._write(reply)
            # Wake on the host's bytes or a signal, at the latest after one loop period; a hung-up
            # pty master reads as EIO at once, so without a host only the pipe is watched.
            if self.host_present:
                select.select([self._master, self._wake_r], [], [],
                              max(0.0, min(_LOOP, next_tx - now)))
            else:
                select.select([self._wake_r], [], [], _ABSENT_POLL)

    def request(self, what: str) -> None:
        """Async-signal-safe: queue 'estop' (toggle) or 'stop' for the loop and wake it."""
        self._requests.append(what)
        self._wake()

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b'!')
        except (BlockingIOError, OSError):
            pass  # pipe full (the loop will drain it) or already closed

    def _serve_requests(self) -> None:
        try:
            while os.read(self._wake_r, 512):
                pass
        except (BlockingIOError, OSError):
            pass
        while self._requests:
            what = self._requests.popleft()
            if what == 'estop':
                self.toggle_estop()
            elif what == 'stop':
                self._stop.set()
            elif what == 'cut':
                self.cut_line(self.cut_seconds)

    def toggle_estop(self) -> None:
        """Press or release the chair-side emergency stop (the loop runs it for SIGUSR1)."""
        with self.lock:
            pressed = not self.firmware.faults & Fault.ESTOP
            self.firmware.set_estop(pressed)
        print(f'chair_emulator: estop {"pressed" if pressed else "released"}', file=sys.stderr,
              flush=True)

    def cut_line(self, seconds: float) -> None:
        """Fault injection.

        For ``seconds`` every byte in either direction is lost, as with a broken cable (the
        pty stays open, so the host sees silence, not a hang-up).
        """
        self._cut_until = time.monotonic() + seconds

    def inject(self, data: bytes) -> None:
        """Write raw bytes to the host between two frames (fault-injection tests)."""
        with self.lock:
            self._write(data)

    def _record_target(self, now: float) -> None:
        target = self.firmware.target(now)
        if target != self.target_history[-1][1]:
            self.target_history.append((now, target))
            del self.target_history[:-1000]
            if self._trace is not None:
                self._trace.write(f'{now:.6f} target {target[0]:.6f} {target[1]:.6f}\n')

    def _write_trace(self, now: float) -> None:
        fw = self.firmware
        commands, handshake_at = self._traced
        if fw.counters.commands != commands:
            u, w = fw.last_command
            self._trace.write(f'{fw.last_command_at:.6f} cmd {u:.6f} {w:.6f}\n')
        if fw.handshake_at != handshake_at:
            self._trace.write(f'{fw.handshake_at:.6f} handshake\n')
        self._traced = (fw.counters.commands, fw.handshake_at)
        self._trace.flush()

    def _read(self) -> bytes:
        chunks = b''
        while True:
            try:
                chunk = os.read(self._master, 4096)
            except BlockingIOError:
                self.host_present = True
                return chunks
            except OSError as exc:
                if exc.errno != errno.EIO:
                    raise
                self.host_present = False  # no process has the pty open
                return chunks
            if not chunk:
                return chunks
            self.host_present = True
            chunks += chunk

    def _write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except BlockingIOError:
            self.dropped_writes += 1  # host not reading: drop, as a UART with a full FIFO would
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            self.host_present = False


def _realtime() -> None:
    """Run like the firmware it stands in for.

    A chair's watchdog runs on its own controller, so host load must not delay it. SCHED_FIFO
    where permitted (root or CAP_SYS_NICE); the loop sleeps in select() between frames, so it
    takes a few percent of one core.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(_RT_PRIORITY))
    except (OSError, AttributeError) as exc:
        print(f'chair_emulator: no real-time scheduling ({exc}); neutral timing then depends on '
              'the host load', file=sys.stderr, flush=True)


def _parse(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog='chair_emulator', description=__doc__.split('\n\n')[0])
    p.add_argument('--link', help='create this symlink to the pty (e.g. /tmp/headchair_chair)')
    p.add_argument('--telemetry-rate', type=float, default=50.0, help='telemetry rate (Hz)')
    p.add_argument('--cmd-timeout', type=float, default=0.08,
                   help='neutral this long (s) after the last valid command (<= 0.1)')
    p.add_argument('--velocity-noise', type=float, nargs=2, default=(0.0, 0.0),
                   metavar=('U', 'OMEGA'), help='measurement noise std (m/s, rad/s)')
    p.add_argument('--theta-scale', type=float, nargs=6, default=None,
                   help='multiply the paper theta_1..6 by these (model mismatch)')
    p.add_argument('--seed', type=int, default=0, help='noise seed')
    p.add_argument('--no-realtime', action='store_true',
                   help='do not ask for SCHED_FIFO (the default, where permitted)')
    p.add_argument('--trace', help='write cmd/target/handshake events to this file')
    p.add_argument('--cut-seconds', type=float, default=2.0,
                   help='SIGUSR2 loses every byte for this long (s)')
    args = p.parse_args(argv)
    if not 0.0 < args.cmd_timeout <= 0.1:
        p.error(f'--cmd-timeout must be in (0, 0.1] s, got {args.cmd_timeout}')
    return args


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parse(argv)
    params = ChairParams()
    if args.theta_scale:
        params = params.scaled(tuple(args.theta_scale))
    firmware = ChairFirmware(params, FirmwareConfig(args.cmd_timeout, 0.5,
                                                    tuple(args.velocity_noise), args.seed))
    if not args.no_realtime:
        _realtime()
    trace = open(args.trace, 'w', encoding='ascii') if args.trace else None
    emulator = ChairEmulator(firmware, args.telemetry_rate, args.link, trace)
    emulator.cut_seconds = args.cut_seconds
    signal.signal(signal.SIGTERM, lambda *_: emulator.request('stop'))
    signal.signal(signal.SIGUSR1, lambda *_: emulator.request('estop'))
    signal.signal(signal.SIGUSR2, lambda *_: emulator.request('cut'))
    print(' '.join(['READY', emulator.path] + ([args.link] if args.link else [])), flush=True)
    try:
        emulator.run()
    except KeyboardInterrupt:
        pass
    finally:
        emulator.close()
        if trace is not None:
            trace.close()
        c = firmware.counters
        s = firmware.parser.stats
        print(f'chair_emulator: {c.commands} commands, {c.refused_commands} refused, '
              f'{s.crc_errors} CRC errors, {s.malformed} malformed, {s.bytes_skipped} bytes '
              f'skipped, {firmware.rx_seq.gaps} sequence gaps', file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
