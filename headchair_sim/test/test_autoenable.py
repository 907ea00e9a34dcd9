"""Demo auto-enable: waits for a still head, calls the gate's services in order, retries."""
from __future__ import annotations

import math

import pytest

from headchair_sim.experiments.sequencer import AutoEnableSequence, StillnessDetector, Step
from headchair_sim.experiments.statusline import RateMeter, Snapshot, format_status, progress_bar


def test_stillness_needs_the_whole_window_within_tolerance() -> None:
    """0.5 s within 1.5°: still; a 2° wobble or an invalid pose restarts the wait."""
    det = StillnessDetector(0.5, math.radians(1.5))
    for i in range(15):                       # 0.47 s at 30 fps: not yet a full window
        det.add(i / 30, 0.0, math.radians(1.0) * (i % 2), True)
    assert not det.still()
    det.add(16 / 30, 0.0, 0.0, True)
    assert det.still()
    det.add(17 / 30, 0.0, math.radians(2.0), True)
    assert not det.still()
    det.add(18 / 30, math.nan, 0.0, True)     # NaN counts as invalid
    assert not det.still()


def test_sequence_order_and_retry() -> None:
    """vision -> wait -> control -> enable; a refusal waits for stillness and retries that step."""
    seq = AutoEnableSequence(calibrate_vision=True, max_attempts=2)
    assert seq.on_still() is Step.VISION_CALIBRATE
    assert seq.on_result(True, '') is Step.WAIT_STILL
    assert seq.on_still() is Step.CONTROL_CALIBRATE
    assert seq.on_result(False, 'head moved') is Step.WAIT_STILL
    assert seq.on_still() is Step.CONTROL_CALIBRATE
    assert seq.on_result(True, '') is Step.ENABLE
    assert seq.on_result(True, '') is Step.DONE
    seq = AutoEnableSequence(calibrate_vision=False, max_attempts=3)
    tol = math.radians(3.0)
    assert seq.accept((0.0, 0.0), tol)                        # first still pose: neutral
    assert seq.on_still() is Step.CONTROL_CALIBRATE
    assert seq.on_result(False, 'head moved') is Step.WAIT_STILL
    assert not seq.accept((math.radians(15.0), 0.0), tol), 'still but pitched: not neutral'
    assert seq.accept((math.radians(1.0), math.radians(-1.0)), tol)
    seq = AutoEnableSequence(calibrate_vision=False, max_attempts=1)
    assert seq.on_still() is Step.CONTROL_CALIBRATE
    assert seq.on_result(False, 'no face') is Step.FAILED


def test_status_line_text() -> None:
    """The line a user reads: degrees with signs, lost angles, state and why, progress."""
    s = Snapshot(fps=29.96, frames=50, total_frames=200, beta=math.radians(-12.34),
                 alpha=math.nan, u=0.1, w=-0.5, state=4, reason='face lost')
    line = format_status(s)
    assert line.startswith('[#####---------------]  25% 30.0 fps')
    assert 'β -12.3°' in line and 'α  lost ' in line
    assert 'u +0.10 m/s' in line and 'ω -0.50 rad/s' in line
    assert line.endswith('STOPPING (face lost)')
    assert progress_bar(3, 0) == ''
    s = Snapshot(fps=30.0, beta=math.nan, alpha=math.nan, eyes=2, vision_calibrated=False,
                 state=0)
    assert 'eyes 2  β uncal   α uncal ' in format_status(s), 'uncalibrated is not lost'
    meter = RateMeter(1.0)
    for i in range(61):
        meter.add(i / 30)
    assert meter.rate(2.0) == pytest.approx(30, abs=1)


class _Gate:
    """Test-local stand-in for the gate's services, recording the calls in order."""

    def __init__(self, node, refuse_first_calibration: bool, vision: bool) -> None:
        from std_srvs.srv import SetBool, Trigger
        self.calls: list = []
        self._refuse = refuse_first_calibration
        if vision:
            node.create_service(Trigger, '/headchair/vision/calibrate', self._vision)
        node.create_service(Trigger, '/headchair/calibrate', self._calibrate)
        node.create_service(SetBool, '/headchair/enable', self._enable)

    def _vision(self, req, resp):
        self.calls.append('vision')
        resp.success = True
        return resp

    def _calibrate(self, req, resp):
        self.calls.append('calibrate')
        resp.success, self._refuse = not self._refuse, False
        resp.message = '' if resp.success else 'head moved'
        return resp

    def _enable(self, req, resp):
        self.calls.append(f'enable {req.data}')
        resp.success = True
        return resp


@pytest.mark.parametrize('vision', [True, False])
def test_autoenable_node_against_a_gate(spinner, vision: bool) -> None:
    """Moving head: no call; still head: (vision,) calibrate (refused, retried), enable true."""
    from rclpy.node import Node
    from headchair_msgs.msg import EyeState, FaceFeatures, HeadAngles
    from headchair_sim.experiments.status_node import AutoEnableNode

    peer = spinner.add(Node('gate', context=spinner.context))
    gate = _Gate(peer, refuse_first_calibration=True, vision=vision)
    pub = peer.create_publisher(HeadAngles, '/headchair/head', 10)
    features = peer.create_publisher(FaceFeatures, '/headchair/features', 10)
    node = spinner.add(AutoEnableNode(context=spinner.context))
    t = [0.0]

    def head(beta: float) -> None:
        t[0] += 1 / 30
        msg = HeadAngles(alpha=0.0, beta=beta, alpha_valid=True, beta_valid=True)
        msg.header.stamp.sec, frac = int(t[0]), t[0] % 1
        msg.header.stamp.nanosec = int(frac * 1e9)
        pub.publish(msg)
        shift = math.degrees(beta) * 0.9                # px: the eyes move with the head
        eyes = FaceFeatures(header=msg.header, face_found=True,
                            right_eye=EyeState(x=140.0 + shift, y=110.0, state=1),
                            left_eye=EyeState(x=170.0 + shift, y=110.0, state=1))
        features.publish(eyes)
        spinner.spin_for(0.01)

    for i in range(60):                        # 2 s of a moving head (±5°)
        head(math.radians(5.0) * math.sin(i / 3))
    assert gate.calls == []
    expected = (['vision'] if vision else []) + ['calibrate', 'calibrate', 'enable True']
    for _ in range(300):
        head(0.0)
        if node.sequence.step is Step.DONE:
            break
    assert gate.calls == expected
    assert node.sequence.step is Step.DONE


def test_eye_stillness_before_vision_calibration() -> None:
    """Vision's neutral: both eyes measured and put (1 px or 3 % of their distance) for 0.25 s."""
    from headchair_sim.experiments.sequencer import EyeStillness
    eyes = EyeStillness(0.25, 1.0, 0.03)
    for i in range(6):                        # 0.17 s: not yet the window
        eyes.add(i / 30, (140.0, 110.0), (170.0, 110.0), True)
    assert not eyes.still()
    for i in range(6, 10):
        eyes.add(i / 30, (140.0 + 0.5 * (i % 2), 110.0), (170.0, 110.0), True)
    assert eyes.still()
    eyes.add(10 / 30, (141.5, 110.0), (171.5, 110.0), True)       # the head starts to turn
    assert not eyes.still()
    eyes.add(11 / 30, (140.0, 110.0), (170.0, 110.0), False)     # an eye lost: start again
    assert not eyes.still()


def test_eye_stillness_spans_the_frames_vision_dropped_while_busy() -> None:
    """A 0.33 s gap between two measured frames (vision busy on its first) is not a restart.

    The eyes were put on both sides of the gap; a window that restarted after it cost the demo
    0.17 s of its auto-enable delay (docs/calibration.md). Two samples are not enough, and a
    move after the gap still counts.
    """
    from headchair_sim.experiments.sequencer import EyeStillness
    eyes = EyeStillness(0.25, 1.0, 0.03)
    eyes.add(0.0, (140.0, 110.0), (170.0, 110.0), True)
    eyes.add(0.333, (140.2, 110.0), (170.0, 110.1), True)
    assert not eyes.still(), 'two frames are not a still window'
    eyes.add(0.367, (140.1, 110.1), (170.1, 110.0), True)
    assert eyes.still()
    eyes.add(0.4, (142.0, 110.0), (172.0, 110.0), True)             # turning now
    assert not eyes.still()
    for i in range(13, 30):                                          # put again, long after
        eyes.add(i / 30, (142.0, 110.0), (172.0, 110.0), True)
    assert eyes.still()
