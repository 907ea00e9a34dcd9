"""Graph-test rig: the real kinematic_node and dynamic_node with a simulated chair.

A head-pose publisher feeds them, and the Eq. 29 chair (headchair_sim, test-only) closes the loop
through /cmd_vel and /odom.
"""
from __future__ import annotations

import math
import time
from typing import Dict, Iterator, List, Optional, Tuple

import pytest

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from headchair_msgs.msg import ControlStatus, HeadAngles
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from headchair_common.qos import command_qos, latched_qos

from headchair_sim import core as sim  # the Eq. 29 chair as the plant (test dependency)


class Rig(Node):
    """Plays the user's head (30 Hz) and the chair (Eq. 29 at 50 Hz, publishing /odom)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('control_test_rig', **kwargs)
        self.head: Optional[Tuple[float, float, bool]] = None  # None = silent camera
        self.last_valid_pub = -math.inf
        self.plant_on = True
        self.odom_override: Optional[Tuple[float, float]] = None
        self.pose = sim.ChairPose()
        self.cmd = (0.0, 0.0)
        self.cmds: List[Tuple[float, float, float]] = []  # (receive time, u, omega)
        self.status: List[ControlStatus] = []
        self.diagnostics: List[DiagnosticArray] = []
        self.head_stamps: set = set()        # (sec, nanosec) of every head pose published
        self.max_head_gap = 0.0              # s between head poses the 30 Hz timer published
        self._last_tick: Optional[float] = None
        self.cmd_stamps: List[Tuple[int, int]] = []
        self._head_pub = self.create_publisher(HeadAngles, '/headchair/head', command_qos())
        self._odom_pub = self.create_publisher(Odometry, '/odom', command_qos())
        self.estop_pub = self.create_publisher(Bool, '/headchair/estop', latched_qos())
        self.create_subscription(Twist, '/cmd_vel', self._on_cmd, command_qos())
        self.create_subscription(ControlStatus, '/headchair/control_status', self.status.append,
                                 command_qos())
        self.create_subscription(TwistStamped, '/headchair/cmd_vel_stamped', lambda m:
                                 self.cmd_stamps.append((m.header.stamp.sec,
                                                         m.header.stamp.nanosec)), command_qos())
        self.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append,
                                 command_qos())
        self.calibrate = self.create_client(Trigger, '/headchair/calibrate')
        self.enable = self.create_client(SetBool, '/headchair/enable')
        self.create_timer(1.0 / 30.0, self._on_head_timer)
        self.create_timer(0.02, self._on_plant_timer)

    def _on_cmd(self, msg: Twist) -> None:
        self.cmd = (msg.linear.x, msg.angular.z)
        self.cmds.append((time.monotonic(), msg.linear.x, msg.angular.z))

    def _on_head_timer(self) -> None:
        now = time.monotonic()
        if self.head is None:
            self._last_tick = None
            return
        if self._last_tick is not None:
            self.max_head_gap = max(self.max_head_gap, now - self._last_tick)
        self._last_tick = now
        alpha, beta, valid = self.head
        msg = HeadAngles()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.alpha, msg.beta = alpha, beta
        msg.alpha_valid = msg.beta_valid = valid
        msg.source = HeadAngles.SOURCE_FUSED
        self.head_stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))
        self._head_pub.publish(msg)
        if valid and math.isfinite(alpha) and math.isfinite(beta):
            self.last_valid_pub = time.monotonic()

    def _on_plant_timer(self) -> None:
        if not self.plant_on:
            return
        u_cmd, w_cmd = self.cmd
        if math.isfinite(u_cmd) and math.isfinite(w_cmd):
            self.pose = sim.step(self.pose, u_cmd, w_cmd, 0.02, sim.ChairParams())
        msg = Odometry()
        msg.header.stamp = self.get_clock().now().to_msg()
        u, w = self.odom_override or (self.pose.u, self.pose.omega)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = u, w
        msg.pose.pose.orientation.z = math.sin(self.pose.psi / 2.0)
        msg.pose.pose.orientation.w = math.cos(self.pose.psi / 2.0)
        self._odom_pub.publish(msg)

    def cmds_since(self, t0: float) -> List[Tuple[float, float, float]]:
        return [c for c in self.cmds if c[0] >= t0]


class Graph:
    """The two real nodes plus the rig, spun by the conftest ``spinner``."""

    def __init__(self, spinner, kinematic: Dict[str, object], dynamic: Dict[str, object]) -> None:
        from rclpy.parameter import Parameter

        from headchair_control.dynamic_node import DynamicNode
        from headchair_control.kinematic_node import KinematicNode

        def overrides(d: Dict[str, object]) -> List[Parameter]:
            return [Parameter(k, value=v) for k, v in d.items()]

        self.spinner = spinner
        self._params = (kinematic, dynamic)
        self.kin = spinner.add(KinematicNode(context=spinner.context,
                                             parameter_overrides=overrides(kinematic)))
        self.dyn = spinner.add(DynamicNode(context=spinner.context,
                                           parameter_overrides=overrides(dynamic)))
        self.rig: Rig = spinner.add(Rig(context=spinner.context))
        assert spinner.spin_until(lambda: len(self.rig.cmds) > 5, 5.0), 'no /cmd_vel at all'

    def starved(self) -> str:
        """Why this process could not keep the user's head at 30 Hz ('' if it could).

        Head poses kinematic_node refused as late by their camera stamp (the rig stamps 'now'),
        or the rig's own 30 Hz timer stalled long enough for the gate's 0.2 s pose timeout.
        """
        late, gap = self.kin._gate.stale_poses, self.rig.max_head_gap
        return ', '.join(([f'{late} late head poses refused'] if late else []) +
                         ([f'the head timer stalled {gap:.2f} s'] if gap > 0.15 else []))

    def restart(self) -> None:
        """Every node of this test destroyed (the test's own too) and the graph built anew."""
        self.spinner.remove_all()
        self.__init__(self.spinner, *self._params)

    def call(self, client, data=None):
        req = client.srv_type.Request()
        if data is not None:
            req.data = data
        return self.spinner.call(client, req, timeout=5.0)

    def head(self, alpha: float, beta: float, valid: bool = True, seconds: float = 0.0) -> None:
        self.rig.head = (alpha, beta, valid)
        if seconds:
            self.spinner.spin_for(seconds)

    def arm(self) -> None:
        """Calibrate on a still head, enable, and pass near neutral: the gate becomes ACTIVE."""
        self.head(0.01, -0.02, seconds=0.1)
        resp = self.call(self.rig.calibrate)
        assert resp.success, resp.message
        resp = self.call(self.rig.enable, True)
        assert resp.success, resp.message
        assert self.spinner.spin_until(lambda: self.state() == ControlStatus.STATE_ACTIVE, 2.0)

    def state(self) -> Optional[int]:
        return self.rig.status[-1].state if self.rig.status else None


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem: pytest.Function) -> Optional[bool]:
    """A graph test that failed while this process starved the head runs again (at most 3 runs).

    The rig, both nodes and the test share one executor thread: a stall of this process (a
    clean-clone suite: a pose 0.193 s old at the gate, on a 2-core machine with 15-39 % steal)
    rightly fades the gate, and the scripted head then never passes neutral again. Late poses
    are the harness starving, not the nodes misbehaving; every other failure fails at once.
    """
    graph = pyfuncitem.funcargs.get('graph')
    if not isinstance(graph, Graph):
        return None
    args = {name: pyfuncitem.funcargs[name] for name in pyfuncitem._fixtureinfo.argnames}
    for attempt in range(1, 4):
        try:
            pyfuncitem.obj(**args)
            return True
        except AssertionError:
            starved = graph.starved()
            if not starved or attempt == 3:
                raise
            print(f'\nrun {attempt} starved ({starved}): running it again', flush=True)
            graph.restart()
    return True


@pytest.fixture
def graph(spinner, request) -> Iterator[Graph]:
    """Nodes with a 0.4 s calibration window (keeps the suite fast), other parameters default.

    Extra kinematic_node overrides via
    ``@pytest.mark.parametrize('graph', [{...}], indirect=True)``.
    """
    extra = getattr(request, 'param', {})
    yield Graph(spinner, {'calibration_duration': 0.4, **extra}, {})
