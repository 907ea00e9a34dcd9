"""chair_emulator with its test hooks on stdout: the fault-injection suite's view of the wheels.

Runs the real chair_emulator (same arguments, same signals: SIGUSR1 = the chair's E-stop) and
prints one line ``T <monotonic s> <u> <omega>`` each time the applied velocity target changes,
so a test in another process reads exactly what the wheels were told and when (CLOCK_MONOTONIC
is shared by every process). SIGUSR2 cuts the serial cable (nothing goes through either way, as
if unplugged) or plugs it back.
"""
from __future__ import annotations

import signal
import sys

from headchair_sim import chair_emulator


class ProbeEmulator(chair_emulator.ChairEmulator):
    """The emulator, reporting every change of its target; its cable can be cut."""

    cable_cut = False

    def _record_target(self, now: float) -> None:
        last = self.target_history[-1]
        super()._record_target(now)
        if self.target_history[-1] is not last:
            t, (u, w) = self.target_history[-1]
            sys.stdout.write(f'T {t:.6f} {u!r} {w!r}\n')
            sys.stdout.flush()

    def _read(self) -> bytes:
        data = super()._read()
        return b'' if ProbeEmulator.cable_cut else data

    def _write(self, data: bytes) -> None:
        if not ProbeEmulator.cable_cut:
            super()._write(data)


def _toggle_cable(*_: object) -> None:
    ProbeEmulator.cable_cut = not ProbeEmulator.cable_cut


if __name__ == '__main__':
    chair_emulator.ChairEmulator = ProbeEmulator  # main() builds the emulator by this name
    signal.signal(signal.SIGUSR2, _toggle_cable)
    sys.exit(chair_emulator.main(sys.argv[1:]))
