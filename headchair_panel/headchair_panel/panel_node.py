"""headchair_panel: the caregiver's web page (debug image, β/α gauges, u/ω, gate, buttons).

The node listens to the graph and keeps a PanelState and the latest debug image as JPEG; the
aiohttp server (server.py) serves them on the asyncio loop of the main thread while rclpy spins
in a second thread. The buttons press the gate's own services and the latched E-stop through
GateButtons, like the keys of the status line and the arm gesture.

    headchair_panel [--host ADDR] [--port N] [--ros-args ...]
"""
from __future__ import annotations

import argparse
import asyncio
import math
import queue
import sys
import threading
from typing import List, Optional

import cv2
import rclpy
from aiohttp import web
from geometry_msgs.msg import Twist
from headchair_msgs.msg import ChairState, ControlStatus, FaceFeatures, HeadAngles
from headchair_msgs.msg import VisionCalibration
from rcl_interfaces.srv import GetParameters
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import Bool, String

from headchair_common.features import measured_eyes
from headchair_common.gate_buttons import ESTOP, GateButtons
from headchair_common.qos import latched_qos
from headchair_common.params import UndeclaredParameterError, check_declared, descriptor
from headchair_common.process import make_executor, ros_process, spin_until
from headchair_control.parameters import declare
from headchair_panel.core.panel import Access, PanelState
from headchair_panel.server import make_app
from headchair_vision.conversions import image_to_bgr

DEAD_ZONE_PARAMS = ('beta_dead_zone', 'alpha_go', 'alpha_stop')


class PanelNode(Node):
    """ROS side of the panel: state in, button presses out."""

    def __init__(self, **kwargs) -> None:
        super().__init__('headchair_panel', **kwargs)
        self.host = declare(self, 'host', '127.0.0.1', 'address to serve on; anything but '
                            'loopback (a tablet on the chair network) needs the printed token')
        self.port = self.declare_parameter('port', 8080, descriptor(
            'TCP port (0: any free port, printed at start)', 0, 65535, integer=True)).value
        self.token = declare(self, 'token', '', 'control token (empty: a new random one at '
                             'every start, printed)')
        self.always_ask = declare(self, 'require_token_in_url', False, 'also on loopback, the '
                                  'page carries no token: controls need #token= in its address')
        self._rate = declare(self, 'image_rate', 10.0, 'largest JPEG encode rate (Hz)', 0.5, 30.0)
        self._quality = self.declare_parameter('jpeg_quality', 70, descriptor(
            'JPEG quality of the debug image', 10, 95, integer=True)).value
        self.state = PanelState()
        self._jpeg: Optional[bytes] = None
        self._last_image = -math.inf
        self._presses: 'queue.Queue[str]' = queue.Queue()
        self._buttons = GateButtons(self, self.state.set_answer)
        self._estop = self.create_publisher(Bool, ESTOP, latched_qos())
        self._params = self.create_client(GetParameters, 'kinematic_node/get_parameters')
        self._params_pending = False
        self.create_subscription(HeadAngles, 'headchair/head', self._on_head, 10)
        self.create_subscription(FaceFeatures, 'headchair/features', self._on_features, 10)
        self.create_subscription(VisionCalibration, 'headchair/vision/calibration',
                                 self._on_vision_calibration, latched_qos())
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, 10)
        self.create_subscription(ChairState, 'headchair/chair_state', self._on_chair, 10)
        self.create_subscription(ControlStatus, 'headchair/gate_status', self._on_gate,
                                 latched_qos())
        self.create_subscription(Bool, ESTOP, self._on_estop, latched_qos())
        self.create_subscription(String, 'headchair/gesture', self._on_gesture, latched_qos())
        self.create_subscription(Image, 'headchair/debug_image', self._on_image, 1)
        self.create_timer(0.02, self._on_presses)
        self._params_timer = self.create_timer(2.0, self._ask_dead_zone)

    # --- graph -> state -----------------------------------------------------------------------
    def _on_head(self, msg: HeadAngles) -> None:
        s = self.state
        s.head_valid = bool(msg.alpha_valid and msg.beta_valid)
        s.beta, s.alpha = msg.beta, msg.alpha

    def _on_features(self, msg: FaceFeatures) -> None:
        self.state.eyes = measured_eyes(msg)

    def _on_vision_calibration(self, msg: VisionCalibration) -> None:
        self.state.vision_calibrated = bool(msg.calibrated)

    def _on_cmd(self, msg: Twist) -> None:
        self.state.u, self.state.w = msg.linear.x, msg.angular.z

    def _on_chair(self, msg: ChairState) -> None:
        self.state.chair_u, self.state.chair_w = msg.linear_velocity, msg.angular_velocity

    def _on_gate(self, msg: ControlStatus) -> None:
        s = self.state
        s.state, s.reason, s.calibrated, s.enabled = msg.state, msg.reason, msg.calibrated, \
            msg.enabled

    def _on_estop(self, msg: Bool) -> None:
        self.state.estop = bool(msg.data)

    def _on_gesture(self, msg: String) -> None:
        self.state.gesture = msg.data

    def _on_image(self, msg: Image) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if now - self._last_image < 1.0 / self._rate:
            return
        self._last_image = now
        try:
            ok, buf = cv2.imencode('.jpg', image_to_bgr(msg),
                                   [cv2.IMWRITE_JPEG_QUALITY, self._quality])
        except ValueError as exc:           # FrameError: a malformed image is shown as none
            self.get_logger().warning(f'debug image not shown: {exc}')
            return
        if ok:
            self._jpeg = buf.tobytes()
            self.state.image_frame += 1

    def _ask_dead_zone(self) -> None:
        """Read the gauges' thresholds from kinematic_node itself (they are per-user YAML)."""
        if self._params_pending or not self._params.service_is_ready():
            return
        self._params_pending = True
        future = self._params.call_async(GetParameters.Request(names=list(DEAD_ZONE_PARAMS)))
        future.add_done_callback(self._on_dead_zone)

    def _on_dead_zone(self, future) -> None:
        self._params_pending = False
        result = future.result() if future.exception() is None else None
        if result is None or len(result.values) != len(DEAD_ZONE_PARAMS):
            return
        values = [v.double_value for v in result.values]
        self.state.dead_zone = dict(zip(DEAD_ZONE_PARAMS, values))
        self.destroy_timer(self._params_timer)

    # --- server -> graph ----------------------------------------------------------------------
    def press(self, action: str) -> None:
        """Called from the web thread: the E-STOP goes out at once, the rest via the ROS thread."""
        if action == 'estop':
            self._estop.publish(Bool(data=True))
            self.state.set_answer('estop', True, 'E-stop engaged')
            self.get_logger().warning('E-STOP pressed on the panel')
            return
        self._presses.put(action)

    def _on_presses(self) -> None:
        while not self._presses.empty():
            action = self._presses.get_nowait()
            self.get_logger().info(f'panel: {action}')
            if action == 'release':
                self._buttons.estop(False)
            elif action == 'calibrate':
                self.state.set_answer('calibrate', True, 'calibrating: hold the head still, '
                                      'looking straight')
                self._buttons.calibrate()
            else:
                self._buttons.enable(action == 'enable')

    def state_json(self) -> dict:
        """The page's state (the server adds the refusal count)."""
        return self.state.to_json(0, False)

    def jpeg(self) -> tuple:
        """(frame number, latest JPEG or None)."""
        return self.state.image_frame, self._jpeg


async def _serve(node: PanelNode, access: Access, stop: threading.Event) -> None:
    app = make_app(node, access, lambda m: node.get_logger().warning(m))
    runner = web.AppRunner(app, access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, node.host, node.port)
    await site.start()
    port = runner.addresses[0][1]
    shown = f'[{node.host}]' if ':' in node.host else node.host
    where = f'http://{shown}:{port}/'
    print(f'headchair_panel: serving {where} (controls need the token; '
          f'{"this page carries it" if access.page_carries_token else "view-only without it"})',
          flush=True)
    print(f'headchair_panel: control token {access.token}  ->  {where}#token={access.token}',
          flush=True)
    try:
        while not stop.is_set() and rclpy.ok():
            await asyncio.sleep(0.1)
    finally:
        await runner.cleanup()


def _spin(executor: Executor, stop: threading.Event) -> None:
    """The ROS thread; a signal's shutdown (or its race, see headchair_common) ends it quietly."""
    try:
        spin_until(executor, stop.is_set)
    except (ExternalShutdownException, RuntimeError):
        if rclpy.ok() and not stop.is_set():
            raise
    finally:
        stop.set()


def _args(argv: List[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='headchair_panel', description=(
        "The caregiver's web panel: debug image, β/α gauges against the dead zone, u and ω, "
        'the gate state, E-STOP, Calibrate, Enable, Disable.'))
    parser.add_argument('--host', help='serve on this address (default 127.0.0.1; another '
                        'address needs the printed token for every control)')
    parser.add_argument('--port', type=int, help='TCP port (default 8080)')
    return parser.parse_args(argv)


def main(args: Optional[List[str]] = None) -> None:
    """Entry point of ``headchair_panel``."""
    argv = sys.argv if args is None else args
    ns = _args(rclpy.utilities.remove_ros_args(argv)[1:])
    overrides = [rclpy.parameter.Parameter(n, value=v)
                 for n, v in (('host', ns.host), ('port', ns.port)) if v is not None]
    with ros_process(argv):
        node = PanelNode(parameter_overrides=overrides)
        try:
            check_declared(node)
        except UndeclaredParameterError as exc:
            print(f'headchair_panel: {exc}', file=sys.stderr, flush=True)
            node.destroy_node()
            raise SystemExit(1) from None
        access = Access(node.host, node.token, node.always_ask)
        executor = make_executor()
        executor.add_node(node)
        stop = threading.Event()
        spinner = threading.Thread(target=_spin, args=(executor, stop), name='panel-ros',
                                   daemon=True)
        spinner.start()
        try:
            asyncio.run(_serve(node, access, stop))
        except OSError as exc:
            print(f'headchair_panel: cannot serve on {node.host}:{node.port}: {exc}',
                  file=sys.stderr, flush=True)
            raise SystemExit(1) from None
        finally:
            stop.set()
            spinner.join(timeout=2.0)
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()


if __name__ == '__main__':
    main()
