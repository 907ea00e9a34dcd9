"""Tests of the shared ROS test fixtures: in-process executor and per-run domain isolation."""
import os
import pathlib
import subprocess
import sys
import textwrap

from headchair_msgs.msg import HeadAngles
from rclpy.node import Node

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_two_local_nodes_exchange_head_angles(spinner, collector_factory):
    """A publisher and a subscriber node in one executor exchange HeadAngles intact."""
    talker = spinner.add(Node('fixture_talker', context=spinner.context))
    listener = spinner.add(Node('fixture_listener', context=spinner.context))
    got = collector_factory()
    listener.create_subscription(HeadAngles, '/fixture/head', got, 10)
    pub = talker.create_publisher(HeadAngles, '/fixture/head', 10)
    assert spinner.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    sent = HeadAngles(alpha=0.05, beta=-0.25, alpha_valid=True, beta_valid=True,
                      source=HeadAngles.SOURCE_FUSED)
    assert spinner.spin_until(lambda: (pub.publish(sent), len(got) >= 3)[1], 5.0)
    msg = got.last
    assert (msg.alpha, msg.beta, msg.source) == (0.05, -0.25, HeadAngles.SOURCE_FUSED)
    assert msg.alpha_valid and msg.beta_valid


def test_a_node_removed_mid_stream_leaves_the_others_spinning(spinner, collector_factory):
    """Foreign nodes destroyed while messages reach them, as the chair-end fault tests do.

    Twenty times a subscriber is added, fed, and removed with messages still arriving; the node
    that stays keeps receiving after every removal (the spinner replaces its executor on each
    removal, see conftest.Spinner.remove) and the process survives the teardowns.
    """
    talker = spinner.add(Node('fixture_flood', context=spinner.context))
    pub = talker.create_publisher(HeadAngles, '/fixture/flood', 50)
    stays = collector_factory()
    keeper = spinner.add(Node('fixture_keeper', context=spinner.context))
    keeper.create_subscription(HeadAngles, '/fixture/flood', stays, 50)
    for i in range(20):
        foreign = spinner.add(Node(f'fixture_foreign_{i}', context=spinner.context))
        got = collector_factory()
        foreign.create_subscription(HeadAngles, '/fixture/flood', got, 50)
        assert spinner.spin_until(lambda: (pub.publish(HeadAngles(beta=0.1)), len(got) >= 3)[1],
                                  5.0), f'foreign subscriber {i} received nothing'
        pub.publish(HeadAngles(beta=0.2))             # in flight while the node goes
        spinner.remove(foreign)
        before = len(stays)
        assert spinner.spin_until(lambda: (pub.publish(HeadAngles(beta=0.3)),
                                           len(stays) >= before + 3)[1], 5.0), \
            f'the remaining subscriber stopped receiving after removal {i}'
    assert foreign not in spinner.executor.get_nodes()
    assert {talker, keeper} <= set(spinner.executor.get_nodes())


def test_run_has_its_own_domain_and_localhost_discovery(ros_domain_id):
    """This run owns a domain id in 1..100 and discovery is loopback only."""
    assert 1 <= ros_domain_id <= 100
    assert os.environ['ROS_DOMAIN_ID'] == str(ros_domain_id)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


_RUN = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {root!r})
    os.environ['HEADCHAIR_DOMAIN_LEASES'] = {leases!r}
    import conftest
    dom = conftest.claim_domain_id()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from headchair_msgs.msg import HeadAngles
    tag = float(sys.argv[1])
    ctx = Context(); rclpy.init(context=ctx, domain_id=dom)
    node = rclpy.create_node('isolation_' + sys.argv[1], context=ctx)
    own, foreign = [0], [0]
    def cb(m):
        (own if m.gamma == tag else foreign)[0] += 1
    node.create_subscription(HeadAngles, '/isolation/head', cb, 50)
    pub = node.create_publisher(HeadAngles, '/isolation/head', 50)
    ex = SingleThreadedExecutor(context=ctx); ex.add_node(node)
    t_end = time.monotonic() + 3.0
    while time.monotonic() < t_end:
        pub.publish(HeadAngles(gamma=tag)); ex.spin_once(timeout_sec=0.02)
    print(dom, own[0], foreign[0], flush=True)
    node.destroy_node(); rclpy.shutdown(context=ctx)
""")


def test_two_concurrent_runs_do_not_see_each_other(tmp_path):
    """Two runs at once get different domains and receive none of each other's messages."""
    script = tmp_path / 'run.py'
    script.write_text(_RUN.format(root=str(ROOT), leases=str(tmp_path / 'leases')))
    env = dict(os.environ)
    procs = [subprocess.Popen([sys.executable, str(script), tag], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for tag in ('1', '2')]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=60)
        assert p.returncode == 0, err
        results.append([int(v) for v in out.split()])
    (dom1, own1, foreign1), (dom2, own2, foreign2) = results
    assert dom1 != dom2
    assert own1 > 10 and own2 > 10, 'each run must hear itself'
    assert foreign1 == 0 and foreign2 == 0
