"""headchair_record and headchair_replay with real DDS: nothing lost, readable everywhere, paced."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from headchair_common.qos import image_qos, latched_qos
from headchair_sim.experiments.bagwriter import BagRecorder
from headchair_sim.experiments.replay import ReplaySource, shift_header_stamp
from headchair_sim.experiments.replay_node import ReplayNode
from headchair_sim.experiments.typestore import build_typestore

sys.path.insert(0, str(Path(__file__).parent))
from drive_script import driving_window, script_time  # noqa: E402


def _recorder(bag: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=str(
        Path(__file__).resolve().parents[1] / 'scripts' / 'fastdds_shm.xml'))
    return subprocess.Popen(
        [sys.executable, '-m', 'headchair_sim.experiments.record_node', '-o', str(bag),
         '--topics', '/camera/image_raw:sensor_msgs/msg/Image', *extra],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM])
def test_record_loses_nothing_at_30fps_640x480(spinner, tmp_path: Path, stop_signal) -> None:
    """90 frames 640x480 bgr8 at 30 fps + 90 HeadAngles + a latched estop: all in the bag."""
    from rclpy.node import Node
    from sensor_msgs.msg import Image
    from headchair_msgs.msg import HeadAngles
    from std_msgs.msg import Bool

    bag = tmp_path / 'bag'
    node = spinner.add(Node('publisher', context=spinner.context))
    images = node.create_publisher(Image, '/camera/image_raw', image_qos())
    heads = node.create_publisher(HeadAngles, '/headchair/head', 10)
    estop = node.create_publisher(Bool, '/headchair/estop', latched_qos())
    estop.publish(Bool(data=False))           # before the recorder exists: latched
    proc = _recorder(bag)
    try:
        assert spinner.spin_until(lambda: images.get_subscription_count() > 0 and
                                  heads.get_subscription_count() > 0 and
                                  estop.get_subscription_count() > 0, 20.0), 'recorder late'
        frame = np.random.default_rng(7).integers(0, 255, 640 * 480 * 3, np.uint8).tobytes()
        img = Image(height=480, width=640, encoding='bgr8', step=640 * 3, data=frame)
        t_next = time.monotonic()
        for i in range(90):
            img.header.stamp = node.get_clock().now().to_msg()
            images.publish(img)
            heads.publish(HeadAngles(header=img.header, beta=0.01 * i, beta_valid=True))
            t_next += 1 / 30
            spinner.spin_until(lambda: time.monotonic() >= t_next, 1.0)
        images.wait_for_all_acked()
        heads.wait_for_all_acked()
    finally:
        proc.send_signal(stop_signal)
        out = proc.communicate(timeout=30)[0]
    assert proc.returncode == 0, out

    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:     # default typestore: definitions come from the bag
        counts = {c.topic: c.msgcount for c in reader.connections}
        betas = [reader.deserialize(d, c.msgtype).beta for c, _, d in
                 reader.messages([c for c in reader.connections if c.topic == '/headchair/head'])]
    assert counts['/camera/image_raw'] == 90
    assert counts['/headchair/head'] == 90
    assert counts['/headchair/estop'] == 1
    assert betas == pytest.approx([0.01 * i for i in range(90)])

    from mcap.reader import make_reader
    with open(bag / 'bag.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s.data.decode() for s in summary.schemas.values()}
    assert 'float64 beta' in schemas['headchair_msgs/msg/HeadAngles']
    per_channel = summary.statistics.channel_message_counts
    assert {c.topic: per_channel[i] for i, c in summary.channels.items()}[
        '/camera/image_raw'] == 90


def _write_bag(path: Path, n: int = 30, period: float = 1 / 30, head_delay: float = 0.0) -> None:
    from rclpy.serialization import serialize_message
    from headchair_msgs.msg import HeadAngles
    from geometry_msgs.msg import Twist

    with BagRecorder(path, build_typestore()) as rec:
        rec.add_topic('/headchair/head', 'headchair_msgs/msg/HeadAngles')
        rec.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist')
        t0 = 1_700_000_000_000_000_000
        for i in range(n):
            t = t0 + int(i * period * 1e9)
            msg = HeadAngles(beta=float(i), beta_valid=True)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
            rec.write('/headchair/head', serialize_message(msg),
                      t + 3_000_000 + int(head_delay * 1e9))
            rec.write('/cmd_vel', serialize_message(Twist()), t + 5_000_000)


@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_replay_keeps_the_recorded_pace(spinner, collector_factory, tmp_path: Path, rate) -> None:
    """30 messages 33 ms apart come out 33/rate ms apart, in order, restamped to now."""
    from rclpy.node import Node
    from headchair_msgs.msg import HeadAngles

    _write_bag(tmp_path / 'bag')
    got = collector_factory()
    sub = spinner.add(Node('listener', context=spinner.context))
    sub.create_subscription(HeadAngles, '/headchair/head', got, 10)
    replay = spinner.add(ReplayNode(ReplaySource(tmp_path / 'bag', ['/headchair/head']),
                                    rate=rate, context=spinner.context))
    assert spinner.spin_until(lambda: len(got) == 30, 10.0), f'only {len(got)} of 30'
    assert [m.beta for m in got.msgs] == list(range(30))
    gaps = np.diff(got.times)
    assert np.median(gaps) == pytest.approx(1 / 30 / rate, abs=0.004)
    span = (got.times[-1] - got.times[0]) * rate
    assert span == pytest.approx(29 / 30, abs=0.05)
    stamp = got.last.header.stamp.sec + got.last.header.stamp.nanosec * 1e-9
    assert abs(time.time() - stamp) < 0.5, 'replayed stamps must look live'
    assert replay.published == {'/headchair/head': 30}


def test_replay_starts_at_the_first_selected_message_not_at_the_bag_start(tmp_path: Path) -> None:
    """A bag whose frames begin 5 s after its other topics replays them with no 5 s wait.

    A recording starts with the graph's start-up (the recorder runs first); a replay that slept
    through it ran a CI replay past its --duration and lost its last 12 frames.
    """
    _write_bag(tmp_path / 'bag', n=10, head_delay=5.0)
    offsets = [i.offset_ns for i in ReplaySource(tmp_path / 'bag', ['/headchair/head']).items()]
    assert len(offsets) == 10 and offsets[0] == 0
    assert np.diff(offsets) == pytest.approx(np.full(9, 1e9 / 30), abs=1e3)
    both = [i.offset_ns for i in ReplaySource(tmp_path / 'bag').items()]
    assert both[0] == 0 and max(both) == pytest.approx(5.0e9 + 9e9 / 30, abs=1e7)


def test_shift_header_stamp_moves_only_the_stamp() -> None:
    """The raw-CDR restamp changes bytes 4..11 and carries the nanosecond overflow."""
    from rclpy.serialization import deserialize_message, serialize_message
    from headchair_msgs.msg import HeadAngles

    msg = HeadAngles(beta=0.25, beta_valid=True)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 10, 900_000_000
    msg.header.frame_id = 'camera'
    raw = serialize_message(msg)
    out = deserialize_message(shift_header_stamp(raw, 200_000_000), HeadAngles)
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (11, 100_000_000)
    assert out.beta == 0.25 and out.header.frame_id == 'camera'
    assert shift_header_stamp(raw, 0) == raw


def test_replay_of_a_missing_topic_names_it(tmp_path: Path) -> None:
    """Asking for a topic the bag does not have is a clear error listing what it has."""
    from headchair_sim.experiments.errors import ExperimentError

    _write_bag(tmp_path / 'bag', n=2)
    with pytest.raises(ExperimentError, match='no topic /nope.*/cmd_vel'):
        ReplaySource(tmp_path / 'bag', ['/nope'])


def _first_command_per_frame(exp, frames: np.ndarray) -> dict:
    """Frame index -> (u, ω) of the first command computed from that frame.

    A command carries its frame's camera stamp; it is paired with the frame by index, not by a
    rounded stamp: the replay shifts every stamp by a constant number of nanoseconds, and keys
    rounded to the millisecond on both sides disagree on up to half the frames (a clean-clone
    suite matched only 136 of ~285).
    """
    cmd = exp.get('/headchair/cmd_vel_stamped')
    idx = np.clip(np.searchsorted(frames, cmd['stamp']), 1, len(frames) - 1)
    idx = np.where(np.abs(frames[idx - 1] - cmd['stamp']) < np.abs(frames[idx] - cmd['stamp']),
                   idx - 1, idx)
    exact = np.abs(frames[idx] - cmd['stamp']) < 1e-4       # stamps are copied, not re-made
    out: dict = {}
    for i, u, w in zip(idx[exact], cmd['u'][exact], cmd['w'][exact]):
        out.setdefault(int(i), (u, w))
    return out


def test_replayed_images_reproduce_the_recorded_cmd_vel(demo_run, run_sh_fed,
                                                        tmp_path: Path) -> None:
    """The demo's recorded frames, replayed through the graph, give the recorded commands again.

    Frame by frame while driving (from 0.6 s into the forward hold to the face loss, read from
    the script), |Δu| <= 0.01 m/s and |Δω| <= 0.1 rad/s on at least 90 % of the frames
    (calibration happens on slightly different frames and the 50 Hz control loop samples the
    frames at different phases).
    """
    from headchair_sim.experiments.series import load_experiment

    tries = iter(range(1, 4))
    replay = run_sh_fed(lambda: tmp_path / f'replay{next(tries)}', '--input', str(demo_run.bag),
                        '--duration', '60')    # a guard (see demo_run), not the length
    assert replay.returncode == 0, replay.output
    rec, rep = load_experiment(demo_run.bag), load_experiment(replay.bag)
    f_rec, f_rep = rec.get('/camera/image_raw')['stamp'], rep.get('/camera/image_raw')['stamp']
    assert f_rep.size == f_rec.size, 'replay lost frames'
    a, b = _first_command_per_frame(rec, f_rec), _first_command_per_frame(rep, f_rep)
    # script time of each recorded frame (tests/drive_script.py: counted from the last)
    script_t = script_time(f_rec, f_rec)
    start, end = driving_window()
    frames = [i for i in a if start <= script_t[i] <= end and i in b]
    expected = (end - start) * 30
    assert len(frames) > 0.5 * expected, \
        f'only {len(frames)} of ~{expected:.0f} frames with a command in both runs'
    moving = np.mean([a[i][0] > 0.05 for i in frames])
    assert moving > 0.5, \
        f'the recorded run drove on {moving:.0%} of {start:.1f}-{end:.1f} s: nothing to compare'
    du = np.array([abs(a[i][0] - b[i][0]) for i in frames])
    dw = np.array([abs(a[i][1] - b[i][1]) for i in frames])
    assert np.mean((du <= 0.01) & (dw <= 0.1)) >= 0.9, \
        f'median |Δu| {np.median(du):.3f} m/s, |Δω| {np.median(dw):.3f} rad/s'
    # The replay calibrates with the user's recorded calibration, not a new guess.
    from headchair_vision.core.offline_calibration import recorded_calibrations
    recorded = recorded_calibrations(str(demo_run.bag))
    replayed = recorded_calibrations(str(replay.bag))
    assert recorded and replayed, 'no calibration on /headchair/vision/calibration'
    np.testing.assert_array_equal(replayed[0][1].right_eye, recorded[0][1].right_eye)
    np.testing.assert_array_equal(replayed[0][1].left_template, recorded[0][1].left_template)
