"""Chair side of the serial protocol: what a wheelchair's microcontroller does, minus the motors.

Pure and clock-free like the host side: the pty runner (chair_emulator) feeds it bytes with
monotonic timestamps, asks it to advance the model, and writes the frames it returns. The model
is the paper's (Eq. 28-29 in headchair_sim.core.dynamics), so the emulator and sim_node move alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from headchair_driver.core import (HOST_TO_CHAIR, PROTOCOL_MAJOR, PROTOCOL_MINOR, CmdVel, Fault,
                                   FrameParser, Hello, HelloAck, ProtocolError, SequenceTracker,
                                   Status, Telemetry, decode, encode)
from headchair_sim.core.dynamics import ChairParams, ChairPose, step


@dataclass(frozen=True)
class FirmwareConfig:
    """Chair-side timing and measurement model.

    Attributes:
        cmd_timeout: the target goes to zero this long (s) after the last valid CMD_VEL; 80 ms
            plus the runner's 4 ms loop keeps neutral within the 100 ms the spec demands, with
            16 ms to spare for a loop woken late on a loaded machine (four 50 Hz commands lost).
        host_timeout: no valid frame at all for this long (s) drops the handshake.
        velocity_noise: standard deviation of the measured (u m/s, omega rad/s).
        seed: seed of the measurement noise.
    """

    cmd_timeout: float = 0.08
    host_timeout: float = 0.5
    velocity_noise: Tuple[float, float] = (0.0, 0.0)
    seed: int = 0


@dataclass
class FirmwareCounters:
    """What the chair saw from the host."""

    commands: int = 0          # CMD_VEL frames applied
    refused_commands: int = 0  # CMD_VEL frames before a valid handshake (ignored)
    hellos: int = 0
    heartbeats: int = 0
    decode_errors: int = 0
    host_losses: int = 0


class ChairFirmware:
    """Chair endpoint: handshake, 100 ms command watchdog, Eq. 28-29 plant, telemetry frames."""

    def __init__(self, params: ChairParams = ChairParams(),
                 config: FirmwareConfig = FirmwareConfig(), start: ChairPose = ChairPose()) -> None:
        self.params = params
        self.config = config
        self.pose = start
        self.parser = FrameParser(HOST_TO_CHAIR)
        self.rx_seq = SequenceTracker()
        self.counters = FirmwareCounters()
        self.faults = Fault.NONE
        self._rng = np.random.default_rng(config.seed)
        self._tx_seq = 0
        self._handshake = False
        self._cmd = (0.0, 0.0)
        self._cmd_at = -math.inf
        self._cmd_seq = 0
        self._last_cmd_rx = -math.inf  # like _cmd_at, but kept across host losses
        self._last_rx = -math.inf
        self.handshake_at = -math.inf  # monotonic time (s) of the last accepted HELLO
        self._t: Optional[float] = None

    @property
    def handshake_ok(self) -> bool:
        return self._handshake

    @property
    def last_command(self) -> Tuple[float, float]:
        """The last valid CMD_VEL (u m/s, omega rad/s)."""
        return self._cmd

    @property
    def last_command_at(self) -> float:
        """Monotonic time (s) of the last valid CMD_VEL (-inf before any)."""
        return self._last_cmd_rx

    def set_estop(self, engaged: bool) -> None:
        """The chair's own emergency stop button: target zero and the ESTOP fault while pressed."""
        self.faults = self.faults | Fault.ESTOP if engaged else self.faults & ~Fault.ESTOP

    def target(self, now: float) -> Tuple[float, float]:
        """Velocity target of the chair's loop: the last command if < cmd_timeout old, else zero."""
        if self.faults & Fault.ESTOP:
            return (0.0, 0.0)
        if self._handshake and now - self._cmd_at <= self.config.cmd_timeout:
            return self._cmd
        return (0.0, 0.0)

    def host_lost(self) -> None:
        """The host closed the port or fell silent: neutral and a new handshake required."""
        if self._handshake:
            self.counters.host_losses += 1
        self._handshake = False
        self._cmd_at = -math.inf
        self.parser.reset()
        self.rx_seq.reset()

    def feed(self, data: bytes, now: float) -> bytes:
        """Bytes from the host; returns the reply frames (HELLO_ACK) to write back."""
        self.advance(now)
        reply = b''
        for frame in self.parser.feed(data):
            try:
                msg = decode(frame)
            except ProtocolError:
                self.counters.decode_errors += 1
                continue
            self._last_rx = now
            self.rx_seq.update(frame.seq)
            if isinstance(msg, Hello):
                self.counters.hellos += 1
                ok = msg.major == PROTOCOL_MAJOR
                self._handshake = ok
                if ok:
                    self.handshake_at = now
                self.faults = self.faults & ~Fault.VERSION if ok else self.faults | Fault.VERSION
                reply += self._frame(HelloAck(PROTOCOL_MAJOR, PROTOCOL_MINOR, ok))
            elif isinstance(msg, CmdVel):
                if not self._handshake:
                    self.counters.refused_commands += 1
                    continue
                self.counters.commands += 1
                self._cmd, self._cmd_at, self._cmd_seq = (msg.u, msg.omega), now, frame.seq
                self._last_cmd_rx = now
            else:
                self.counters.heartbeats += 1
        return reply

    def advance(self, now: float) -> None:
        """Integrate the model up to ``now`` with the target held since the previous call."""
        if self._handshake and now - self._last_rx > self.config.host_timeout:
            self.host_lost()
        if self._t is not None and now > self._t:
            u, w = self.target(self._t)
            self.pose = step(self.pose, u, w, now - self._t, self.params)
        self._t = now if self._t is None else max(self._t, now)

    def telemetry(self, now: float) -> bytes:
        """One TELEMETRY frame with the measured velocities at ``now``."""
        self.advance(now)
        status, faults = Status.NONE, self.faults
        if self._handshake:
            status |= Status.HANDSHAKE_OK
        if now - self._last_rx <= self.config.host_timeout:
            status |= Status.HOST_PRESENT
        if self._handshake and now - self._cmd_at <= self.config.cmd_timeout:
            status |= Status.CMD_ACTIVE
        else:
            faults |= Fault.CMD_TIMEOUT
        noise = self._rng.normal(0.0, 1.0, 2) * np.asarray(self.config.velocity_noise)
        u, w = self.pose.u + float(noise[0]), self.pose.omega + float(noise[1])
        return self._frame(Telemetry(u, w, status, faults, self._cmd_seq))

    def _frame(self, msg: object) -> bytes:
        out = encode(msg, self._tx_seq)  # type: ignore[arg-type]
        self._tx_seq = (self._tx_seq + 1) & 0xFF
        return out
