"""Real processes: SIGKILL of driver_node; driver_node + chair_emulator as the graph runs them."""
import os
import re
import signal
import subprocess
import sys
import time

from headchair_msgs.msg import ChairState

from headchair_sim.core import steady_state_velocity

# The console scripts next to the interpreter running the tests: wherever the checkout lives.
BIN = os.path.dirname(sys.executable) + os.sep


def _start_driver(port: str) -> subprocess.Popen:
    return subprocess.Popen([BIN + 'driver_node', '--ros-args', '-p', f'port:={port}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
    _, err = proc.communicate(timeout=5)
    return err or ''


def test_killing_the_driver_sends_the_chair_to_neutral_within_100_ms(spinner, emulator, chair_link,
                                                                     cmd_source):
    """SIGSTOP, then SIGKILL (no goodbye frame possible): the chair is neutral within 100 ms.

    Each time the emulator's target is zero <= 100 ms after the last command frame it received.
    """
    driver = _start_driver(chair_link)
    try:
        cmd_source.command = (0.4, 0.2)
        assert spinner.spin_until(
            lambda: emulator.firmware.target(time.monotonic()) == (0.4, 0.2), 60.0)
        # Frozen host (port still open, no frames): only the chair's own watchdog can act.
        driver.send_signal(signal.SIGSTOP)
        assert spinner.spin_until(lambda: emulator.target_history[-1][1] == (0.0, 0.0), 2.0)
        frozen = emulator.target_history[-1][0] - emulator.firmware.last_command_at
        assert 0.0 < frozen <= 0.1, frozen
        driver.send_signal(signal.SIGCONT)
        assert spinner.spin_until(
            lambda: emulator.firmware.target(time.monotonic()) == (0.4, 0.2), 5.0)
        driver.kill()
        driver.wait(timeout=5)
        killed_at = time.monotonic()
        assert spinner.spin_until(lambda: emulator.target_history[-1][1] == (0.0, 0.0), 2.0)
        zero_at = emulator.target_history[-1][0]
        last_cmd = emulator.firmware.last_command_at
        assert last_cmd <= killed_at
        assert zero_at - last_cmd <= 0.1, zero_at - last_cmd
    finally:
        if driver.poll() is None:
            driver.kill()
        driver.communicate(timeout=5)


def test_driver_and_emulator_processes_stand_in_for_the_chair(spinner, tmp_path, cmd_source,
                                                              collector_factory):
    """chair_emulator --link X, driver_node -p port:=X: /cmd_vel moves the chair (ChairState)."""
    link = str(tmp_path / 'ttyCHAIR')
    emu = subprocess.Popen([BIN + 'chair_emulator', '--link', link], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    driver = None
    try:
        assert re.fullmatch(r'READY /dev/pts/\d+ ' + re.escape(link) + '\n', emu.stdout.readline())
        driver = _start_driver(link)
        states = collector_factory()
        cmd_source.create_subscription(ChairState, '/headchair/chair_state', states, 50)
        cmd_source.command = (0.3, -0.2)
        want = steady_state_velocity(0.3, -0.2)
        assert spinner.spin_until(lambda: states.last is not None
                                  and abs(states.last.linear_velocity - want[0]) < 0.01
                                  and abs(states.last.angular_velocity - want[1]) < 0.01, 60.0)
        assert states.last.link_state == ChairState.LINK_CONNECTED
        err = _stop(driver)
        assert driver.returncode == 0, err
        assert 'Traceback' not in err
    finally:
        if driver is not None and driver.poll() is None:
            driver.kill()
        emu.send_signal(signal.SIGTERM)
        _, emu_err = emu.communicate(timeout=5)
    assert emu.returncode == 0
    m = re.search(r'(\d+) commands, 0 refused, 0 CRC errors, 0 malformed, 0 bytes skipped, '
                  r'0 sequence gaps', emu_err)
    assert m and int(m.group(1)) > 20, emu_err
