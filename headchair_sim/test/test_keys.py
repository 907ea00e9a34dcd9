"""The helper's keys: what each typed key does and how the status line names them."""
from __future__ import annotations

import math
import os
import pty

import pytest

from headchair_sim.experiments.keys import TerminalKeys
from headchair_sim.experiments.statusline import Snapshot, format_status, key_action


def test_each_key_and_nothing_else() -> None:
    """c e d, space and Esc, x, q (either case); any other key does nothing."""
    actions = ['calibrate', 'enable', 'disable', 'release', 'quit']
    assert [key_action(k) for k in 'cedxq'] == actions
    assert key_action('C') == 'calibrate' and key_action(' ') == key_action('\x1b') == 'estop'
    assert all(key_action(k) is None for k in 'abfz1\r\n\t[')


def test_the_line_names_the_keys_first_and_the_answer_last() -> None:
    """A narrow terminal cuts the detail, never the keys; the gesture and the answer follow."""
    s = Snapshot(fps=30.0, beta=0.0, alpha=math.radians(15.0), u=0.0, w=0.0, state=5,
                 reason='emergency stop engaged', gesture='disarmed', note='estop: E-stop engaged',
                 keys=True)
    line = format_status(s, 400)
    assert line.startswith('[c cal e en d dis spc/Esc STOP x rel q quit] 30.0 fps')
    assert line.endswith('ESTOP (emergency stop engaged) | gesture disarmed | '
                         'estop: E-stop engaged')
    assert format_status(s, 60).startswith('[c cal e en d dis spc/Esc STOP x rel q quit]')


def test_keys_from_a_real_terminal_without_echo_and_restored() -> None:
    """Typed bytes arrive at once (cbreak, no echo); closing gives the terminal back as it was."""
    import termios
    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        keys = TerminalKeys(os.ttyname(slave))
        assert keys.read() == ''
        os.write(master, b'c \x1b')
        got = ''
        for _ in range(100):
            got += keys.read()
            if len(got) == 3:
                break
        assert got == 'c \x1b'
        mode = termios.tcgetattr(slave)
        assert not mode[3] & termios.ECHO and not mode[3] & termios.ICANON
        keys.close()
        assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def test_no_terminal_is_a_clear_error(tmp_path) -> None:
    """Not a terminal (a file): OSError naming it, so the status line runs without keys."""
    path = tmp_path / 'not-a-tty'
    path.write_text('')
    with pytest.raises(OSError, match='not a terminal'):
        TerminalKeys(str(path))
