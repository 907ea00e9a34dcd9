"""Single keys from the controlling terminal, for the helper sitting next to the chair.

The status line runs in the background of ./run.sh with its standard input on /dev/null, so it
opens the terminal itself. The terminal is put in cbreak mode without echo (a key acts at once,
Ctrl-C still interrupts) and restored on close, also when the process is interrupted.
"""
from __future__ import annotations

import os
import termios
import tty
from typing import Optional

__all__ = ['TerminalKeys']


class TerminalKeys:
    """Non-blocking reader of typed keys; ``read`` returns what was typed since the last call."""

    def __init__(self, path: str = '/dev/tty') -> None:
        self._fd: Optional[int] = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
        try:
            self._saved = termios.tcgetattr(self._fd)
            tty.setcbreak(self._fd, termios.TCSANOW)   # also turns echo off
        except termios.error as exc:
            os.close(self._fd)
            self._fd = None
            raise OSError(f'{path} is not a terminal: {exc}') from None

    def read(self) -> str:
        """Keys typed since the last call ('' when none)."""
        if self._fd is None:
            return ''
        try:
            return os.read(self._fd, 256).decode('utf-8', errors='replace')
        except (BlockingIOError, InterruptedError):
            return ''

    def close(self) -> None:
        """Give the terminal back as it was."""
        if self._fd is not None:
            try:
                termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
            except termios.error:
                pass
            os.close(self._fd)
            self._fd = None
