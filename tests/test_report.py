"""headchair_report on a synthetic bag whose latencies, stops and enabled time are known."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from headchair_sim.experiments.bagwriter import BagRecorder
from headchair_sim.experiments.figures import FIGURES
from headchair_sim.experiments.report import main as report_main
from headchair_sim.experiments.series import load_experiment
from headchair_sim.experiments.summary import latency, safety_stops, time_in
from headchair_sim.experiments.typestore import build_typestore

FPS = 30.0
T0 = 1_700_000_000.0           # stamps in seconds since the epoch, like a live run
DURATION = 10.0
# Gate timeline: (start s, state, enabled, reason). 4 = STOPPING, 5 = ESTOP.
GATE = [(0.0, 0, False, 'no neutral pose'), (1.0, 1, False, 'calibrated'),
        (2.0, 3, True, 'enabled'), (6.0, 4, True, 'face lost'),
        (6.5, 2, True, 'waiting for neutral'), (7.0, 3, True, 'neutral reached'),
        (9.0, 5, False, 'estop pressed')]


def _stamp(msg, t: float) -> None:
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))


def _gate(t: float) -> tuple:
    return [g for g in GATE if g[0] <= t][-1]


def write_synthetic_bag(path: Path) -> None:
    """10 s of a drive: frames at 30 fps, each stage at a fixed latency behind its frame."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Twist, TwistStamped
    from headchair_msgs.msg import ControlStatus, FaceFeatures, HeadAngles
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Image

    topics = {'/camera/image_raw': 'sensor_msgs/msg/Image',
              '/headchair/features': 'headchair_msgs/msg/FaceFeatures',
              '/headchair/pose/homography': 'headchair_msgs/msg/HeadAngles',
              '/headchair/pose/flow': 'headchair_msgs/msg/HeadAngles',
              '/headchair/head': 'headchair_msgs/msg/HeadAngles',
              '/headchair/cmd_vel_ref': 'geometry_msgs/msg/Twist',
              '/cmd_vel': 'geometry_msgs/msg/Twist',
              '/headchair/cmd_vel_stamped': 'geometry_msgs/msg/TwistStamped',
              '/odom': 'nav_msgs/msg/Odometry',
              '/headchair/control_status': 'headchair_msgs/msg/ControlStatus',
              '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
    out = []

    def put(topic: str, msg, recv: float) -> None:
        out.append((recv, topic, serialize_message(msg)))

    x = y = yaw = 0.0
    n = int(DURATION * FPS)
    for i in range(n):
        t = T0 + i / FPS
        beta = math.radians(20.0) * math.sin(2 * math.pi * i / n)
        img = Image(height=24, width=32, encoding='mono8', step=32, data=bytes(32 * 24))
        _stamp(img, t)
        put('/camera/image_raw', img, t + 0.002)
        feat = FaceFeatures(face_found=True, num_corners=40)
        _stamp(feat, t)
        put('/headchair/features', feat, t + 0.004)
        for topic, lat, b in (('/headchair/pose/homography', 0.005, beta + 0.01),
                              ('/headchair/pose/flow', 0.005, beta - 0.01),
                              ('/headchair/head', 0.001 * (1 + i % 10), beta)):
            ha = HeadAngles(alpha=0.1, beta=b, alpha_valid=True, beta_valid=True)
            _stamp(ha, t)
            put(topic, ha, t + lat)
        state, enabled = _gate(t - T0)[1:3]
        u, w = (0.1, 4.0 * math.tanh(beta)) if state == 3 else (0.0, 0.0)
        put('/headchair/cmd_vel_ref', Twist(), t + 0.007)
        cmd = TwistStamped()
        cmd.twist.linear.x, cmd.twist.angular.z = u, w
        _stamp(cmd, t)
        put('/cmd_vel', cmd.twist, t + 0.009)
        put('/headchair/cmd_vel_stamped', cmd, t + 0.010)
        x, y, yaw = x + u * math.cos(yaw) / FPS, y + u * math.sin(yaw) / FPS, yaw + w / FPS
        od = Odometry()
        _stamp(od, t)
        od.pose.pose.position.x, od.pose.pose.position.y = x, y
        q = od.pose.pose.orientation
        q.z, q.w = math.sin(yaw / 2), math.cos(yaw / 2)
        od.twist.twist.linear.x, od.twist.twist.angular.z = u, w
        put('/odom', od, t + 0.001)
        if i % 3 == 0:   # 10 Hz gate status
            _, state, enabled, reason = _gate(t - T0)
            st = ControlStatus(state=state, enabled=enabled, calibrated=state > 0,
                               estop=state == 5, reason=reason)
            _stamp(st, t)
            put('/headchair/control_status', st, t + 0.0005)
    diag = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.ERROR,
                                                    name='vision', message='no face')])
    _stamp(diag, T0 + 6.0)
    put('/diagnostics', diag, T0 + 6.0)
    out.sort(key=lambda r: r[0])
    with BagRecorder(path, build_typestore()) as rec:
        for topic, msgtype in topics.items():
            rec.add_topic(topic, msgtype)
        for recv, topic, data in out:
            rec.write(topic, data, int(round(recv * 1e9)))


@pytest.fixture(scope='module')
def synthetic_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp('report') / 'bag'
    write_synthetic_bag(path)
    return path


def test_latency_percentiles_come_from_stamps(synthetic_bag: Path) -> None:
    """Per-stage latency is receive time minus the frame stamp carried by each message."""
    exp = load_experiment(synthetic_bag)
    feats = exp.get('/headchair/features')
    assert latency(feats.recv, feats['stamp']).p50 == pytest.approx(4.0, abs=0.01)
    head = exp.get('/headchair/head')
    lat = latency(head.recv, head['stamp'])          # 1..10 ms, evenly
    assert lat.n == 300
    assert lat.p50 == pytest.approx(5.5, abs=0.01)
    assert lat.max == pytest.approx(10.0, abs=0.01)
    cmd = exp.get('/headchair/cmd_vel_stamped')
    assert latency(cmd.recv, cmd['stamp']).p99 == pytest.approx(10.0, abs=0.01)


def test_enabled_time_and_safety_stops(synthetic_bag: Path) -> None:
    """Enabled from 2 s to 9 s; two stops: face lost at 6 s, estop at 9 s, with reasons."""
    exp = load_experiment(synthetic_bag)
    s = exp.get('/headchair/control_status')
    assert time_in(s.recv, s['enabled'], exp.start + exp.duration) == pytest.approx(7.0, abs=0.11)
    stops = safety_stops(exp)
    assert [(st.state, st.reason) for st in stops] == [('STOPPING', 'face lost'),
                                                       ('ESTOP', 'estop pressed')]
    assert [st.t for st in stops] == pytest.approx([6.0, 9.0], abs=0.11)


def test_report_writes_every_figure_and_summary(synthetic_bag: Path, tmp_path: Path) -> None:
    """The CLI writes the five paper-style figures (drawn, not blank) and a summary.md."""
    import matplotlib.image as mpimg

    out = tmp_path / 'report'
    assert report_main([str(synthetic_bag), '-o', str(out)]) == 0
    for name in FIGURES:
        img = mpimg.imread(out / name)
        assert img.shape[0] > 200 and img.std() > 0.05, name
    text = (out / 'summary.md').read_text()
    assert '- frames: 300 (camera 30.0 fps)' in text
    assert '| frame -> /headchair/head (fused) | 300 | 5.5 |' in text
    assert '2 safety stop(s).' in text and '| 6.00 | STOPPING | face lost |' in text
    assert '| ERROR | vision | no face | 1 |' in text
    assert '- time enabled: 7.0' in text


def test_path_follows_the_commands(synthetic_bag: Path) -> None:
    """The odometry path length equals u times the time ACTIVE (0.1 m/s for 6 s)."""
    exp = load_experiment(synthetic_bag)
    odom = exp.get('/odom')
    length = np.sum(np.hypot(np.diff(odom['x']), np.diff(odom['y'])))
    assert length == pytest.approx(0.6, abs=0.01)


def test_unreadable_bag_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A folder that is not a bag gives exit status 2 and names the path."""
    assert report_main([str(tmp_path), '-o', str(tmp_path / 'r')]) == 2
    assert str(tmp_path) in capsys.readouterr().err


def test_latency_counts_the_first_command_per_frame() -> None:
    """A 50 Hz controller repeats a frame's stamp: only the first command per frame counts."""
    stamp = np.array([10.0, 10.0, 10.0, 10.1, 10.1, 0.0])
    recv = np.array([10.005, 10.025, 10.045, 10.107, 10.127, 10.2])
    lat = latency(recv, stamp)
    assert lat.n == 2
    assert lat.max == pytest.approx(7.0, abs=1e-6)
