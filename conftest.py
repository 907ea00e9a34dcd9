"""Shared pytest fixtures: an isolated ROS 2 domain per test run and in-process executors.

Every pytest run claims its own ``ROS_DOMAIN_ID`` (an flock-held lease, so two runs on one
machine never share a domain: measured, LOCALHOST discovery alone does not isolate them) and
forces ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (this workplace allows loopback traffic only).
Subprocesses started by tests inherit both through ``os.environ``.
"""
from __future__ import annotations

import fcntl
import os
import pathlib
import time
from typing import TYPE_CHECKING, Callable, Iterator, List, Optional

import pytest

if TYPE_CHECKING:   # the annotations only; rclpy is imported where a fixture runs
    import rclpy.client
    import rclpy.context
    import rclpy.node

ROOT = pathlib.Path(__file__).resolve().parent
_LEASE_DIR = pathlib.Path(os.environ.get('HEADCHAIR_DOMAIN_LEASES', '/tmp/headchair-domain-leases'))
# Fast DDS maps domain ids to UDP ports; 1..100 stays inside the valid range with room per domain.
_DOMAIN_RANGE = range(1, 101)
_lease_file = None


def claim_domain_id() -> int:
    """Hold an exclusive lease on a free domain id for the life of this process."""
    global _lease_file
    _LEASE_DIR.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % len(_DOMAIN_RANGE)
    ids = list(_DOMAIN_RANGE)
    for i in ids[start:] + ids[:start]:
        f = open(_LEASE_DIR / f'{i}.lock', 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        _lease_file = f
        return i
    raise RuntimeError(f'no free ROS domain id in {_DOMAIN_RANGE} (leases in {_LEASE_DIR})')


def pytest_configure(config: pytest.Config) -> None:
    """Isolate this run before anything initializes rclpy."""
    os.environ['ROS_DOMAIN_ID'] = str(claim_domain_id())
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_STATIC_PEERS', None)
    os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')


@pytest.fixture(scope='session')
def ros_domain_id() -> int:
    """The domain id this test run owns."""
    return int(os.environ['ROS_DOMAIN_ID'])


@pytest.fixture
def ros_context(ros_domain_id: int) -> Iterator['rclpy.context.Context']:
    """A fresh, initialized rclpy context on this run's domain, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


class Spinner:
    """A SingleThreadedExecutor plus event-driven waiting helpers for in-process graph tests."""

    def __init__(self, context: 'rclpy.context.Context') -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self._nodes: List['rclpy.node.Node'] = []

    def add(self, node: 'rclpy.node.Node') -> 'rclpy.node.Node':
        """Spin ``node`` in this executor and destroy it at teardown."""
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def remove(self, node: 'rclpy.node.Node') -> None:
        """Stop spinning ``node`` and destroy it now (a restart: its successor takes its name).

        The executor keeps the callbacks of its last wait, with their entities marked in use,
        across ``spin_once`` calls until its next wait or its shutdown; a node destroyed while
        they are held leaves them to be destroyed after it, in rclpy's
        ``destroy_when_not_in_use`` (ros2/rclpy#319, #663: a segfault, seen once in this suite
        after a test that destroyed a foreign node mid-run). So the executor is shut down and
        replaced by a fresh one spinning the other nodes before the node is destroyed, the
        order headchair_common.process keeps in every node's process.
        """
        self._nodes.remove(node)
        self._replace_executor()
        node.destroy_node()

    def _replace_executor(self) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.executor.shutdown(timeout_sec=1.0)
        self.executor = SingleThreadedExecutor(context=self.context)
        for other in self._nodes:
            self.executor.add_node(other)

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Spin until ``predicate()`` is true or ``timeout`` seconds pass; return the predicate."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed wall-clock span (for 'nothing must happen' assertions)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - time.monotonic())))

    def call(self, client: 'rclpy.client.Client', request: object, timeout: float = 5.0) -> object:
        """Call a service through the executor (never blocking it) and return the response."""
        if not self.spin_until(client.service_is_ready, timeout):
            raise TimeoutError(f'service {client.srv_name} not available after {timeout} s')
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout):
            raise TimeoutError(f'service {client.srv_name} did not answer in {timeout} s')
        return future.result()

    def remove_all(self) -> None:
        """Stop spinning and destroy every node added so far (a test's graph built anew)."""
        nodes, self._nodes = self._nodes, []
        self._replace_executor()
        for node in nodes:
            node.destroy_node()

    def close(self) -> None:
        """Shut the executor down first, then destroy the nodes (see :meth:`remove`)."""
        self.executor.shutdown(timeout_sec=1.0)
        nodes, self._nodes = self._nodes, []
        for node in nodes:
            node.destroy_node()


@pytest.fixture
def spinner(ros_context: 'rclpy.context.Context') -> Iterator[Spinner]:
    """An in-process executor on this run's domain that spins the project's real node classes."""
    s = Spinner(ros_context)
    try:
        yield s
    finally:
        s.close()


class Collector:
    """Keeps every message received on one topic, with its receive time."""

    def __init__(self) -> None:
        self.msgs: list = []
        self.times: List[float] = []

    def __call__(self, msg: object) -> None:
        self.msgs.append(msg)
        self.times.append(time.monotonic())

    @property
    def last(self) -> Optional[object]:
        return self.msgs[-1] if self.msgs else None

    def __len__(self) -> int:
        return len(self.msgs)


@pytest.fixture
def collector_factory() -> Callable[[], Collector]:
    """Make message collectors for subscriptions in graph tests."""
    return Collector


class VisionCalibrator:
    """The calibrate press of the user protocol: look straight ahead when the camera starts.

    Calls ``headchair/vision/calibrate`` once vision has measured both eyes in ``frames``
    frames in a row (vision_node starts uncalibrated and reports no angle before it).
    """

    def __init__(self, spinner: Spinner, frames: int = 5) -> None:
        from headchair_msgs.msg import FaceFeatures
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_srvs.srv import Trigger

        self._request = Trigger.Request()
        self.frames, self._run, self.future = frames, 0, None
        self.node = spinner.add(Node('vision_calibrator', context=spinner.context))
        self._client = self.node.create_client(Trigger, 'headchair/vision/calibrate')
        self.node.create_subscription(FaceFeatures, 'headchair/features', self._on_features,
                                      QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))

    def _on_features(self, msg: object) -> None:
        from headchair_common.features import measured_eyes
        self._run = self._run + 1 if measured_eyes(msg) == 2 else 0
        if self._run >= self.frames and self.future is None and self._client.service_is_ready():
            self.future = self._client.call_async(self._request)

    @property
    def calibrated(self) -> bool:
        """Whether the press was answered with success."""
        return self.future is not None and self.future.done() and \
            self.future.result() is not None and bool(self.future.result().success)


@pytest.fixture
def vision_calibrator(spinner: Spinner) -> Callable[..., VisionCalibrator]:
    """Make the probe that calibrates vision_node on the first still frontal frames."""
    return lambda frames=5: VisionCalibrator(spinner, frames)
