"""People drive a real graph: a helper with keys in a real terminal, a caregiver in a browser.

The input is the rendered ``helper_drive`` sequence (twelve times neutral for 6 s, then pitched
forward, go, for 3 s), written once to a video file: a file plays at its own pace even when
the machine is too busy to render live. The tests act as people do: they read what the
terminal or the page shows (α, the gate state, the answer to the last button), press keys
(tmux send-keys) or click (chromium through WebDriver), and check the chair at the emulator end
through /headchair/chair_state: the velocity the emulated chair reports over the serial link.

"Stopped at the emulator" is measured as the emulator's own velocity starting to fall: its
model (Eq. 29) only decelerates once the target it received is zero, so the first telemetry
below the cruising speed dates the zero command at the chair; the speed then decays to rest.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import time
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CRUISE = 0.05          # m/s: the head drives when the chair goes faster than this
REST = 0.005           # m/s: the chair is at rest below this
HELPER_CYCLES = 12     # of helper_drive in the video (a refused press costs one)


class Pane:
    """One tmux server of our own (its own socket), one pane running ./run.sh."""

    def __init__(self, command: str) -> None:
        self.socket = f'headchair-test-{uuid.uuid4().hex[:8]}'
        self._tmux('new-session', '-d', '-s', 'run', '-x', '250', '-y', '40', command)

    def _tmux(self, *args: str) -> str:
        return subprocess.run(['tmux', '-L', self.socket, *args], capture_output=True, text=True,
                              timeout=10, check=True).stdout

    def keys(self, *keys: str) -> None:
        self._tmux('send-keys', '-t', 'run', *keys)

    def text(self) -> str:
        try:
            return self._tmux('capture-pane', '-p', '-t', 'run')
        except subprocess.CalledProcessError:
            return ''

    def status(self) -> str:
        """The live status line (the last line the status node drew)."""
        lines = [ln for ln in self.text().splitlines() if ' fps ' in ln]
        return lines[-1] if lines else ''

    def close(self) -> None:
        """Quit the run as a person would, then end the terminal (run.sh also stops on SIGHUP)."""
        if 'RUN-EXIT' not in self.text():
            self.keys('q')
            deadline = time.monotonic() + 30
            while 'RUN-EXIT' not in self.text() and time.monotonic() < deadline:
                time.sleep(0.2)
        subprocess.run(['tmux', '-L', self.socket, 'kill-server'], capture_output=True, timeout=10)


def _neutral_at(t: float) -> bool:
    """Whether the user of helper_drive looks straight ahead ``t`` s into the video.

    What a helper or a caregiver sees on the person; 1 s of margin each side.
    """
    script = helper_drive_script()
    cycle = sum(k.ramp_s + k.hold_s for k in script[:2])
    return 1.0 <= t % cycle <= script[0].ramp_s + script[0].hold_s - 1.0


def _time_to_press(t: float) -> bool:
    """A person presses Calibrate when the user has looked straight ahead a while and goes on.

    The gate averages 1 s of poses; 2 s more of neutral after ``t`` leave room for a loaded
    machine's late poses (a press late in the neutral takes the pitch that follows into the
    average and is refused).
    """
    return _neutral_at(t) and _neutral_at(t + 2.0)


class Chair:
    """Every ChairState the chair end published: (its stamp s, u m/s, ω rad/s)."""

    def __init__(self, spinner) -> None:
        from headchair_msgs.msg import ChairState
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.samples: list = []
        node = spinner.add(Node('people_test_chair', context=spinner.context))
        # deep queue: a blocking click must not cost samples
        node.create_subscription(ChairState, '/headchair/chair_state', self._on, QoSProfile(
            depth=500, reliability=ReliabilityPolicy.RELIABLE))

    def _on(self, msg) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if msg.linear_velocity == msg.linear_velocity:      # NaN: link down, no measurement
            self.samples.append((t, msg.linear_velocity, msg.angular_velocity))

    @property
    def u(self) -> float:
        return self.samples[-1][1] if self.samples else float('nan')

    def driving(self) -> bool:
        return self.u > CRUISE

    def going(self) -> bool:
        """Driving and not slowing down (the head still says go)."""
        return len(self.samples) > 1 and self.driving() and \
            self.samples[-1][1] >= self.samples[-2][1] - 1e-6

    def stop_latency(self, t0: float) -> float:
        """s from wall time ``t0`` to the first measured fall below the speed held before it."""
        before = [u for t, u, _ in self.samples if t <= t0]
        assert before and before[-1] > CRUISE, 'the chair was not driving at the stop'
        assert len(before) > 1 and before[-1] >= before[-2] - 1e-6, 'already slowing down'
        after = next((t for t, u, _ in self.samples if t > t0 and u < before[-1] - 1e-4), None)
        return math.inf if after is None else after - t0

    def rested_since(self, t0: float) -> bool:
        """Came to rest after ``t0`` and stayed at rest since."""
        after = [abs(u) < REST for t, u, _ in self.samples if t > t0]
        return True in after and all(after[after.index(True):])


class VideoClock:
    """Seconds into the helper video: frames camera_node has published / the video's rate.

    Counted from its CameraInfo, and never below the count in its 1 Hz diagnostics.

    A caregiver looks at the person; the test reads where the video is from the camera's own
    frames (a file is never dropped and plays late when the machine is loaded), not from when
    the page first showed an image.
    """

    def __init__(self, spinner, fps: float = 30.0) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from headchair_common.qos import image_qos
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import CameraInfo
        self.frames, self.fps = 0, fps
        node = spinner.add(Node('people_test_clock', context=spinner.context))
        # deep queue: a test process starved for more than image_qos's 5 frames must not
        # undercount, or it presses late in the video
        qos = QoSProfile(depth=300, reliability=image_qos().reliability)
        node.create_subscription(CameraInfo, '/camera/camera_info', self._on, qos)
        # frames published before this subscription matched (discovery is slow on a loaded
        # machine; a clock that missed them pressed Calibrate on the pitch after the neutral, and
        # vision took the bowed head as neutral) are in camera_node's own count
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, qos)

    def _on(self, _msg) -> None:
        self.frames += 1

    def _on_diagnostics(self, msg) -> None:
        for st in msg.status:
            if st.name == 'headchair_vision: camera':
                published = {kv.key: kv.value for kv in st.values}.get('frames_published')
                if published is not None:
                    self.frames = max(self.frames, int(published))

    def seconds(self) -> float:
        return self.frames / self.fps


@pytest.fixture(scope='module')
def helper_video(tmp_path_factory) -> Path:
    """The helper_drive sequence as an MJPG video, 12 cycles (a refused press costs one)."""
    from headchair_vision.core.render import RenderConfig
    from headchair_vision.core.sequences import helper_drive, sample, write_sequence
    folder = tmp_path_factory.mktemp('helper_drive')
    video = folder / 'helper_drive.avi'
    write_sequence(RenderConfig(), sample(helper_drive(HELPER_CYCLES)), video,
                   folder / 'helper_drive.csv')
    return video


@pytest.fixture
def chair(spinner) -> Chair:
    """The chair end as the tests watch it."""
    return Chair(spinner)


@pytest.mark.skipif(shutil.which('tmux') is None, reason='tmux is not installed')
def test_a_helper_drives_with_keys(tmp_path, spinner, chair, helper_video) -> None:
    """c calibrates, e enables (the head drives), space and Esc stop at once, x, d, q."""
    out = tmp_path / 'run'
    cmd = (f'cd {ROOT} && ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} ./run.sh '
           f'--input {helper_video} --chair emulator --no-record --no-auto-enable --out {out}; '
           'echo RUN-EXIT $?; sleep 60')
    clock = VideoClock(spinner)
    pane = Pane(cmd)
    try:
        def wait(pred, timeout: float, what: str) -> None:
            if not spinner.spin_until(pred, timeout):
                logs = ' | '.join(f'{p.name}: {p.read_text()[-400:]}'
                                  for p in sorted((out / 'logs').glob('*.log')))
                pytest.fail(f'{what}; pane:\n{pane.text()}\nlogs: {logs}')

        wait(lambda: 'keys: c calibrate' in pane.text() and ' 0.0 fps' not in pane.status()
             and pane.status() != '', 120, 'the status line never showed frames')
        assert '[c cal e en d dis spc/Esc STOP x rel q quit]' in pane.status()
        # The helper presses c while the user looks straight ahead with both eyes found (vision
        # reports no angle before it is calibrated); again at the next neutral if the gate
        # refused (a loaded machine may skip frames during the 1 s average).
        for attempt in range(3):
            wait(lambda: 'eyes 2' in pane.status() and _time_to_press(clock.seconds()), 60,
                 'never both eyes on a neutral head')
            # after a refused press vision is calibrated (only the gate refused): angles show
            assert attempt > 0 or 'uncal' in pane.status(), \
                'angles shown before vision was calibrated'
            pane.keys('c')
            wait(lambda: 'calibrate: ' in pane.status() or 'calibrate REFUSED' in pane.status(),
                 8, 'calibration had no answer')
            if 'calibrate: ' in pane.status():
                break
        wait(lambda: 'DISABLED' in pane.status(), 3, 'calibration did not succeed')
        pane.keys('e')
        wait(lambda: 'enable: ' in pane.status(), 5, 'enable had no answer')
        wait(chair.driving, 20, 'the head did not drive')
        assert 'ACTIVE' in pane.status()

        def stop_with(key: str) -> float:
            """Press ``key`` while driving: zero at the chair, latched though the head says go."""
            t0 = time.time()
            pane.keys(key)
            wait(lambda: 'ESTOP' in pane.status(), 2, 'the line did not show the E-stop')
            wait(lambda: chair.rested_since(t0), 5, f'{key} did not stop the chair')
            spinner.spin_for(1.0)
            assert chair.rested_since(t0), 'moved again under the E-stop'
            return chair.stop_latency(t0)

        wait(chair.going, 20, 'the head did not drive')
        stop_s = stop_with('Space')
        pane.keys('e')
        wait(lambda: 'enable REFUSED' in pane.status(), 5, 'enable was not refused under E-stop')
        pane.keys('x')
        wait(lambda: 'E-stop released' in pane.status(), 3, 'x did not release')
        wait(lambda: 'DISABLED' in pane.status().split('|')[0], 3, 'the gate did not leave ESTOP')
        pane.keys('e')
        wait(chair.going, 30, 'did not drive again after release and enable')
        esc_s = stop_with('Escape')
        pane.keys('x')
        pane.keys('d')
        wait(lambda: 'disable: disabled' in pane.status(), 5, 'd had no answer')
        pane.keys('q')
        wait(lambda: 'RUN-EXIT 0' in pane.text(), 60, 'q did not end the run cleanly')
        # a key reaches the chair through the status node, the gate and the driver
        print(f'keys: space to zero at the chair {stop_s:.3f} s, Esc {esc_s:.3f} s')
        assert stop_s < 0.5 and esc_s < 0.5, f'key to zero at the chair: {stop_s:.2f} s, ' \
            f'{esc_s:.2f} s'
    finally:
        pane.close()


CHROME_FLAGS = ('--headless=new', '--no-sandbox', '--disable-gpu',
                '--disable-background-networking', '--disable-component-update', '--disable-sync',
                '--no-first-run', '--window-size=1360,720')


@pytest.fixture
def graph(tmp_path, helper_video):
    """scripts/graph.sh with the emulator chair and the panel; the camera starts on request.

    Without gesture_node: on this busy machine vision once lost both eyes of the steady face for
    1.5 s, which the gesture took for a closure and disarmed (the safe way) under the test.
    """
    logs = tmp_path / 'logs'
    err = open(tmp_path / 'graph.err', 'w')
    graph_sh = ['bash', str(ROOT / 'scripts' / 'graph.sh'), '--domain',
                os.environ['ROS_DOMAIN_ID'], '--log-dir', str(logs)]
    procs = [subprocess.Popen(graph_sh + [
        '--chair', 'emulator', '--panel', '127.0.0.1', '--only',
        'vision_node,fusion_node,kinematic_node,dynamic_node,chair_emulator,driver_node,'
        'headchair_panel', '--node-args', 'headchair_panel=-p port:=0',
        '--node-args', 'vision_node=-p debug_image_rate:=10.0'], stderr=err, text=True)]

    def start_camera() -> None:
        """The video plays from here (as run.sh starts the camera once the graph listens)."""
        procs.append(subprocess.Popen(graph_sh + [
            '--chair', 'none', '--only', 'camera_node',
            '--node-args', f'camera_node=-p source:={helper_video}'],
            stderr=subprocess.DEVNULL, text=True))
    try:
        yield start_camera, logs
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGTERM)
        for proc in procs:
            proc.wait(timeout=60)
        err.close()


def helper_drive_script() -> list:
    """The keyframes of the video's sequence."""
    from headchair_vision.core.sequences import helper_drive
    return helper_drive(HELPER_CYCLES)


def _panel_url(logs: Path, timeout: float = 120.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        log = logs / 'headchair_panel.log'
        m = re.search(r'serving (http://\S+)', log.read_text()) if log.exists() else None
        if m:
            return m.group(1)
        time.sleep(0.2)
    raise AssertionError(f'the panel did not start: {list(logs.glob("*.log"))}')


def _panel_pid(logs: Path) -> int:
    m = re.search(r'started headchair_panel \(pid (\d+)\)', (logs.parent / 'graph.err').read_text())
    return int(m.group(1))


@pytest.mark.skipif(shutil.which('chromedriver') is None or shutil.which('chromium') is None,
                    reason='chromium and chromium-driver are not installed')
def test_a_caregiver_drives_from_the_panel(tmp_path, spinner, chair, graph) -> None:
    """Chromium: live image, Calibrate, Enable drives, E-STOP on a stale page ≤ 0.2 s, lost link."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    start_camera, logs = graph
    url = _panel_url(logs)
    options = Options()
    options.binary_location = shutil.which('chromium')
    for flag in CHROME_FLAGS + (f'--user-data-dir={tmp_path / "chromium"}',):
        options.add_argument(flag)
    browser = webdriver.Chrome(service=Service(shutil.which('chromedriver')), options=options)
    try:
        def text(element_id: str) -> str:
            return browser.find_element(By.ID, element_id).text

        def wait(pred, timeout: float, what: str) -> None:
            if not spinner.spin_until(pred, timeout):
                pytest.fail(f'{what}; page: {browser.find_element(By.TAG_NAME, "body").text}; '
                            'logs: ' + ' | '.join(f'{p.name}: {p.read_text()[-300:]}'
                                                  for p in sorted(logs.glob('*.log'))))

        def alpha() -> float:
            m = re.match(r'([+-]\d+\.\d)°', text('alpha'))
            return float(m.group(1)) if m else math.nan

        def frame() -> int:
            return int(browser.find_element(By.ID, 'image').get_attribute('data-frame') or 0)

        browser.get(url)
        wait(lambda: text('state') not in ('—', 'NO CONTROL'), 60, 'no gate state on the page')
        clock = VideoClock(spinner)
        start_camera()
        wait(lambda: frame() >= 1, 60, 'no image on the page')
        first = frame()
        wait(lambda: frame() >= first + 5, 10, 'the image does not update')
        assert browser.execute_script(
            'return document.getElementById("image").naturalWidth') == 320
        # The caregiver sees the user look straight ahead (the first seconds of every cycle of
        # the video, read off the frames the camera published) with both eyes found, and
        # presses Calibrate; again at the next neutral if the gate refused.
        for _ in range(3):
            wait(lambda: text('eyes') == '2' and _time_to_press(clock.seconds()), 60,
                 'never both eyes on a neutral head')
            assert text('alpha').startswith('uncal') or 'calibrate: ' in text('answer'), \
                'an angle shown before vision was calibrated'
            browser.find_element(By.ID, 'calibrate').click()
            wait(lambda: text('answer').startswith('calibrate: ') and 'calibrating:' not in
                 text('answer'), 10, 'Calibrate had no answer')
            if 'calibrate: calibrated' in text('answer'):
                break
        wait(lambda: text('state') == 'DISABLED', 3, 'Calibrate did not calibrate')
        browser.find_element(By.ID, 'enable').click()
        wait(chair.driving, 20, 'Enable after Calibrate did not let the head drive')
        wait(lambda: text('state') == 'ACTIVE', 2, 'the page does not say ACTIVE')
        shot = os.environ.get('HEADCHAIR_PANEL_SCREENSHOT')
        if shot:                                    # the panel of a driving chair, for the docs
            spinner.spin_for(0.5)
            browser.save_screenshot(shot)
        wait(lambda: chair.u < REST, 15, 'the head did not come back to neutral')
        # the rest of the page goes stale (every request but the E-STOP's hangs until it times
        # out, as on a network that drops them): the page says so and disables its other
        # buttons; E-STOP still stops the chair
        browser.execute_script(
            'window.realFetch = window.fetch; window.fetch = (u, o) => String(u).includes('
            '"/api/estop") ? window.realFetch(u, o) : new Promise((_, no) => o && o.signal && '
            'o.signal.addEventListener("abort", () => no(new Error("timed out"))));')
        wait(lambda: browser.find_element(By.ID, 'banner').is_displayed(), 5,
             'the stale page did not say so')
        assert not browser.find_element(By.ID, 'enable').is_enabled()
        wait(chair.going, 30, 'the head did not drive on its next go')
        before = time.time()
        browser.find_element(By.ID, 'estop').click()
        t0 = browser.execute_script('return window.estopPressedAt')   # when the page got it
        assert before <= t0 <= time.time()
        wait(lambda: chair.rested_since(t0), 5, 'E-STOP did not stop the chair')
        latency = chair.stop_latency(t0)
        print(f'E-STOP: click dispatched {t0 - before:.3f} s after WebDriver was asked; '
              f'press to zero at the chair {latency:.3f} s')
        wait(lambda: 'delivered' in text('estop-result'), 3, 'the page did not confirm the stop')
        browser.execute_script('window.fetch = window.realFetch;')
        wait(lambda: text('state').startswith('ESTOP'), 5, 'the page does not show the E-stop')
        spinner.spin_for(1.0)
        assert chair.rested_since(t0), 'moved again under the E-stop'
        # the panel process freezes: the page says so and its buttons send nothing
        pid = _panel_pid(logs)
        os.kill(pid, signal.SIGSTOP)
        try:
            wait(lambda: browser.find_element(By.ID, 'banner').is_displayed(), 5,
                 'the page did not say it lost its connection')
            assert not browser.find_element(By.ID, 'enable').is_enabled()
            assert browser.find_element(By.ID, 'estop').is_enabled()
        finally:
            os.kill(pid, signal.SIGCONT)
        wait(lambda: not browser.find_element(By.ID, 'banner').is_displayed(), 10,
             'the page did not recover its connection')
        assert latency <= 0.2, f'E-STOP click to zero at the chair: {latency:.3f} s'
    finally:
        browser.quit()
