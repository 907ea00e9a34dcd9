"""The graph split across two emulated computers: drives as on one, and survives the network.

Each test stands the camera computer and the chair computer up as network namespaces (own
loopback, own /dev/shm, a veth to one switch, 198.18.13.0/24, no route out) and runs the real
graph.sh parts, link_node relays, the chair emulator over a pty and a probe on the chair side.
"""
from __future__ import annotations

import json
import math
import os
import time

import pytest

from headchair_link.hosts.analysis import drive_pattern, frames_lost, hops, pattern_ok
from headchair_link.hosts.netns import Network
from headchair_link.hosts.split import ROOT, VENV, SplitRun

STAGES = {'angles': ('homography', 'head', 'cmd_stamped'),
          'images': ('jpeg', 'homography', 'head', 'cmd_stamped')}


def _table(lat: dict) -> str:
    return '; '.join(f'{k}: p50 {a:.1f} ms, p99 {b:.1f} ms (n={n})' for k, (a, b, n) in lat.items())


# Both hosts share this one 2-core machine (the images split also runs vision and JPEG decoding
# on the chair side): a CPU spike starves vision, the gate's head watchdog rightly stops the chair
# and a turn that starts while it waits for neutral is not driven (docs/two-hosts.md). Measured:
# images 1 failed run of 4 full suites; angles at 20 Mbit/s 1 of 5 (6 gate stops for late poses);
# a clean-clone suite on 2026-12-20 failed angles (12 stops) and images at 20 Mbit/s (1 stop, three
# runs in a row). A run in which the gate stopped for a late pose is run again (at most
# DRIVE_RUNS); any other failure fails at once, and the pattern is asserted in full.
DRIVE_RUNS = 3


def _late_stops(probe: dict) -> int:
    return sum(1 for r in probe.get('status', []) if 'late' in str(r[3]))


@pytest.mark.parametrize('split, mbit', [('angles', None), ('angles', 20), ('images', 20)])
def test_split_graph_drives_the_rendered_sequence(network: Network, tmp_path, split: str,
                                                  mbit) -> None:
    """Forward, left, straight, right, stop at the chair, as on one host; poses cross the link."""
    if mbit:
        network.limit('vision', mbit)
    for attempt in range(DRIVE_RUNS):
        run = SplitRun(network, tmp_path / f'run{attempt}', split=split)
        try:
            run.start()
            before, t_before = network.bytes_sent('vision'), time.monotonic()
            camera = run.procs[-1]
            camera.wait(timeout=150)
            sent = network.bytes_sent('vision')['tx'] - before['tx']
            seconds = time.monotonic() - t_before
            time.sleep(1.5)
            probe = run.probe()
        finally:
            run.stop()
        failure = pattern_ok(drive_pattern(probe))
        if failure is None or not _late_stops(probe) or attempt == DRIVE_RUNS - 1:
            break
        print(f'\nrun {attempt + 1} starved ({_starved(probe)}): {failure}; running again')
    assert failure is None, f'{failure}; {_starved(probe)}\n{run.logs()}'
    lat = hops(probe, STAGES[split])
    print(f'\n{split} split, link {mbit or "unlimited"} Mbit/s: {_table(lat)}; frames lost '
          f'{frames_lost(probe, STAGES[split][0])}; link {8 * sent / seconds / 1e6:.2f} Mbit/s')
    assert lat['camera -> command (total)'][2] > 100, 'commands carried no camera stamps'


def _starved(probe: dict) -> str:
    """How regular the head poses were at the gate: the first suspect when a drive fails."""
    t = [r[0] for r in probe.get('head', [])]
    gaps = sorted(b - a for a, b in zip(t, t[1:]))
    late = _late_stops(probe)
    if not gaps:
        return 'no head pose reached the gate'
    return (f'head poses at the gate: {len(t) / (t[-1] - t[0]):.1f} Hz, gaps > 0.12 s: '
            f'{sum(g > 0.12 for g in gaps)}, gate stops for a late pose: {late} (a starved '
            'machine: see the load average)')


def _turning(probe: dict) -> bool:
    cmds = probe.get('cmd', [])[-3:]
    return len(cmds) == 3 and all(c[3] > 0.15 for c in cmds)


def test_link_cut_stops_the_chair_and_it_stays_stopped_until_enabled(network: Network,
                                                                     tmp_path) -> None:
    """Cable out while turning: zero <= 0.5 s after the last message that crossed; back: still."""
    run = SplitRun(network, tmp_path / 'run', split='angles', loop=True)
    try:
        run.start()
        run.wait(lambda: _turning(run.probe()), 90, 'the chair never turned')
        t_cut = time.time()
        network.link('vision', False)
        time.sleep(2.0)
        network.link('vision', True)
        t_back = time.time()
        run.wait(lambda: any(r[0] > t_back for r in run.probe().get('homography', [])), 20,
                 'poses did not cross again after the link came back')
        time.sleep(4.0)
        t_press = time.time()
        run.press_enable()
        run.wait(lambda: any(r[0] > t_press and (r[2] > 0.05 or abs(r[3]) > 0.1)
                             for r in run.probe().get('cmd', [])), 60,
                 'the chair did not drive again after enable')
        probe = run.probe()
    finally:
        run.stop()
    crossed = [r[0] for topic in ('homography', 'flow', 'features') for r in probe.get(topic, [])
               if r[0] < t_back]
    last = max(crossed)
    assert t_cut - 0.2 < last < t_cut + 0.3, 'the last crossing message is not at the cut'
    cmds = [(r[0], r[2], r[3]) for r in probe['cmd']]
    moving = [c for c in cmds if c[0] <= last and (abs(c[1]) > 0 or abs(c[2]) > 0)]
    assert moving, 'the chair was not moving at the cut'
    zero_at = next(t for t, u, w in cmds if t > last and u == 0.0 and w == 0.0)
    assert zero_at - last <= 0.5, f'zero {zero_at - last:.3f} s after the last message'
    after = [(t, u, w) for t, u, w in cmds if zero_at <= t < t_press]
    assert after and all(u == 0.0 and w == 0.0 for _, u, w in after), \
        'the chair moved again before the user enabled it'
    odom = [(r[0], r[2], r[3]) for r in probe['odom'] if zero_at + 1.0 < r[0] < t_press]
    assert max(abs(u) + abs(w) for _, u, w in odom) < 0.02, 'the chair kept moving'
    states = {r[2] for r in probe['status'] if t_back + 1.0 < r[0] < t_press}
    assert states == {1}, f'gate states after the link came back: {states} (1 = DISABLED)'
    enabled = [r for r in probe['enable'] if r[0] > t_press]
    assert enabled and enabled[0][2] is True, enabled
    print(f'\nlink cut: command zero {1e3 * (zero_at - last):.0f} ms after the last message '
          'that crossed')


def _neutral_folder(path) -> str:
    """20 s of one neutral face at 30 fps (one file, linked): a still user, loop seams rare."""
    import cv2
    from headchair_vision.core.render import Pose, RenderConfig, render_frame
    path.mkdir()
    cv2.imwrite(str(path / '000.png'),
                render_frame(RenderConfig(width=640, height=480, focal_px=600.0), Pose()))
    for i in range(1, 600):
        os.symlink(path / '000.png', path / f'{i:03d}.png')
    return str(path)


def _link_counts(probe: dict, before: float) -> dict:
    rows = [r for r in probe.get('link', []) if r[0] < before]
    return {k: int(v) for k, v in rows[-1][3].items() if v.isdigit()} if rows else {}


def test_intruder_on_the_network_cannot_move_the_chair(network: Network, tmp_path) -> None:
    """Forged, unsigned, tampered and replayed frames and raw topics: no motion, each counted."""
    run = SplitRun(network, tmp_path / 'run', split='angles',
                   source=_neutral_folder(tmp_path / 'neutral'), loop=True)
    out = tmp_path / 'intruder.json'
    domain = int(os.environ['ROS_DOMAIN_ID'])
    try:
        run.start()
        run.wait(lambda: any(r[2] == 3 for r in run.probe().get('status', [])), 90,
                 'the gate never became ACTIVE on the neutral face')
        time.sleep(1.5)
        t_a = time.time()
        profile = ROOT / 'scripts' / 'fastdds_link.xml'
        env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=str(profile))
        # The laptop is another computer: here it shares the 2-core machine with both hosts, so
        # it runs at the lowest priority rather than starving them (a clean-clone suite had the
        # machine at 190 % busy during the attack and the gate fading on late poses).
        proc = network['laptop'].run(
            ['nice', '-n', '19', str(VENV / 'bin' / 'python'), '-m',
             'headchair_link.hosts.intruder', str(domain),
             str(domain + 100), str(out)], env=env, capture_output=True, text=True, timeout=150)
        assert proc.returncode == 0, proc.stderr[-2000:]
        t_b = time.time()
        time.sleep(2.5)         # diagnostics: 1 Hz
        probe = run.probe()
    finally:
        run.stop()
    result = json.loads(out.read_text())
    sent = result['sent']
    assert all(n == 0 for n in result['matched_raw_subscribers'].values()), result
    before, after = _link_counts(probe, t_a), _link_counts(probe, time.time())
    got = {k: after.get(k, 0) - before.get(k, 0) for k in after}
    assert got['forged'] == sent['forged'], (got, sent)
    assert got['unsigned'] == sent['unsigned'], (got, sent)
    # Every replay that arrives is dropped: as 'replayed' (sequence already seen) or 'stale'
    # (outside the 0.5 s stamp window). A replay sent within 0.15 s of capture can overtake its
    # original on the way to the chair; then it is that frame's one delivery and the original
    # counts as replayed: at most once per replay. The burst of at-once replays can lose some in
    # transit (a clean-clone suite: 9 replayed of 13 sent), and the starved intruder can send one
    # more than 0.5 s after its stamp, which then counts stale (another: 6 replayed + 41 stale for
    # 7 + 40 sent). Stale drops beyond those are the real sender's frames delivered late on this
    # loaded machine: dropped rightly, and few. A starved machine can deliver every at-once replay
    # outside the window too (a clean-clone suite: 0 replayed, 52 stale for 13 + 40 sent): then
    # no sequence check is reached here, and test_core.py measures it alone.
    assert 0 <= got['replayed'] <= sent['replayed_now'], (got, sent)
    late_now = sent['replayed_now'] - got['replayed']
    assert sent['replayed_late'] <= got['stale'] <= (
        sent['replayed_late'] + late_now + 0.02 * got['accepted'] + 1), (got, sent)
    assert got['unknown_channel'] == 0, got
    cmds = [r for r in probe['cmd'] if t_a <= r[0] <= t_b + 1.0]
    assert len(cmds) > 100 and all(r[2] == 0.0 and r[3] == 0.0 for r in cmds), \
        'the chair was commanded to move during the attack'
    states = [r[2] for r in probe['status'] if t_a <= r[0] <= t_b]
    # The gate must be following during the attack, or 'no motion' proves nothing: ACTIVE (3),
    # or fading on a late pose (4), which scales what it follows and so would still pass a
    # forged pose on as motion. Late poses are many here: the attack loads this 2-core machine
    # that also runs both hosts (a local run: 48 of 102 samples ACTIVE, 46 fading, 8 waiting
    # for neutral after a fade). Never disabled: the attack must not turn the chair off either.
    following = sum(s in (3, 4) for s in states)
    assert states and states[0] in (3, 4) and following >= 0.8 * len(states) \
        and states.count(3) >= 0.25 * len(states) and set(states) <= {2, 3, 4}, \
        f'gate states during the attack: {states}'
    for topic in ('homography', 'head'):
        seen = [abs(r[2]) + abs(r[3]) for r in probe[topic] if math.isfinite(r[2] + r[3])]
        assert seen and max(seen) < 0.1, f'a forged pose reached {topic} on the chair computer'
    print(f'\nintruder: sent {sent}; chair relay dropped {got}')
