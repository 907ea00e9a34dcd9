"""camera_node: /camera/image_raw + /camera/camera_info from a webcam, file, folder or render.

A grab thread reads the source (a webcam read blocks until the next frame) and hands frames over
under a lock; a timer publishes each frame exactly once. A webcam frame is stamped at grab time
and only the newest is kept (a late frame is worth less than a fresh one); frames of files,
folders and renders are never dropped (the grab thread waits for the timer, at most 2 queued) and
are stamped when published. A source that stops delivering is reported on /diagnostics and nothing
is
published for it: no frame is ever repeated.
"""
from __future__ import annotations

import collections
import threading
import time
from typing import Deque, Optional, Tuple

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from headchair_common.params import descriptor
from headchair_common.qos import command_qos, image_qos
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from std_msgs.msg import Header

from .compressed import bgr_to_compressed
from .conversions import bgr_to_image, intrinsics_to_camera_info
from .core.errors import SourceError
from .core.render import RenderConfig
from .core.sources import (DEFAULT_FPS, FrameSource, Intrinsics, load_camera_info_yaml,
                           open_source)
from .node_util import run


class CameraNode(Node):
    """Publishes frames of one source with real timestamps and the matching CameraInfo."""

    def __init__(self, **kwargs) -> None:
        super().__init__('camera_node', **kwargs)
        p = self.declare_parameter
        source = p('source', '/dev/video0', descriptor(
            "'render' (built-in ground-truth sequence), 'pose-file:PATH' (a rendered head "
            'steered live by a text file), a V4L2 device /dev/videoN, an image folder or a '
            'video file')).value
        self._seq = p('sequence', 'driving', descriptor(
            'rendered sequence name when source=render: driving, static, sweep, face_loss, '
            'lighting, closed_eyes')).value
        width = p('width', 640, descriptor('requested webcam width (px)', 16, 4096, True)).value
        height = p('height', 480, descriptor('requested webcam height (px)', 16, 4096, True)).value
        fps = p('fps', 0.0, descriptor(
            "frame rate (Hz); 0: the source's own (a video file's container rate; "
            f'{DEFAULT_FPS:g} for a render, an image folder or the webcam request)',
            0.0, 240.0)).value
        self._loop = p('loop', False, descriptor(
            'restart a file, folder or rendered sequence at its end')).value
        self._exit_at_end = p('exit_at_end', False, descriptor(
            'exit (code 0) when a non-looping input ends, e.g. for a scripted demo')).value
        info_path = p('camera_info_url', '', descriptor(
            'ROS camera_info YAML with the intrinsics (file path or file:// URL); '
            'empty: focal_px')).value
        self._focal = p('focal_px', 0.0, descriptor(
            'focal length (px) when no camera_info YAML is given; 0: 0.9375 * width',
            0.0, 1e5)).value
        self._frame_id = p('frame_id', 'camera_optical_frame', descriptor('header.frame_id')).value
        self._stall_s = p('stall_timeout', 1.0, descriptor(
            'no frame for this long (s) from a live source: ERROR on /diagnostics',
            0.05, 60.0)).value
        self._wait_subs = p('wait_for_subscribers', 0, descriptor(
            'publish the first frame only once this many subscribers of /camera/image_raw (and '
            '/compressed) are matched (file, folder and render inputs then lose no frame to DDS '
            'discovery)',
            0, 64, True)).value
        self._jpeg = p('jpeg_quality', 0, descriptor(
            'also publish camera/image_raw/compressed (JPEG of this quality, 1-100) for a '
            'vision_node on another computer; 0: raw images only', 0, 100, True)).value
        noise = p('render_noise', 2.0, descriptor(
            "sensor noise (grey levels, Gaussian sigma) of the 'render' and 'pose-file' sources: "
            'a real camera never sends two bit-identical frames, and fusion reads a source that '
            'repeats a bit-identical angle as frozen; 0: noise-free frames', 0.0, 20.0)).value
        self._intr_file: Optional[Intrinsics] = None
        if info_path:
            self._intr_file = load_camera_info_yaml(info_path.removeprefix('file://'))
        # Open eagerly: a missing device or unreadable file is an error at start (SourceError).
        self._source: FrameSource = open_source(source, self._loop, width, height, fps, self._seq,
                                                RenderConfig(noise_sigma=noise))
        self._fps = self._source.fps
        own = ' (its own rate)' if fps <= 0 else ''
        self.get_logger().info(f'source {source}: {self._fps:g} fps{own}')
        self._source_name = source
        self._image_pub = self.create_publisher(Image, 'camera/image_raw', image_qos())
        self._info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', image_qos())
        self._jpeg_pub = (self.create_publisher(CompressedImage, 'camera/image_raw/compressed',
                                                image_qos()) if self._jpeg else None)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', command_qos())
        self._lock = threading.Lock()
        self._queue: Deque[Tuple[np.ndarray, Optional[rclpy.time.Time]]] = collections.deque()
        self._space = threading.Condition(self._lock)
        self._error = ''
        self._ended = False
        self._published = 0
        self._last_grab = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._grab_loop, name='camera-grab', daemon=True)
        self._thread.start()
        self.create_timer(0.5 / self._fps, self._publish_pending)
        self.create_timer(1.0, self._publish_diagnostics)
        self.done = False

    def _grab_loop(self) -> None:
        """Read the source at its own pace (files: fps; webcams: blocking read)."""
        period = 1.0 / self._fps
        next_t = time.monotonic()
        while not self._stop.is_set():
            if not self._source.live:
                delay = next_t - time.monotonic()
                if delay > 0 and self._stop.wait(delay):
                    return
                next_t = max(next_t + period, time.monotonic() - period)
            try:
                frame = self._source.read()
            except SourceError as exc:
                with self._lock:
                    self._error = str(exc)
                    self._queue.clear()
                return
            if frame is None:
                with self._lock:
                    self._ended = True
                return
            with self._lock:
                if self._source.live:
                    self._queue.clear()
                    self._queue.append((frame, self.get_clock().now()))
                else:
                    while len(self._queue) >= 2 and not self._stop.is_set():
                        self._space.wait(0.1)
                    self._queue.append((frame, None))
                self._last_grab = time.monotonic()

    def _publish_pending(self) -> None:
        subs = self._image_pub.get_subscription_count() + (
            self._jpeg_pub.get_subscription_count() if self._jpeg_pub is not None else 0)
        if self._published == 0 and subs < self._wait_subs:
            self.get_logger().info(f'waiting for {self._wait_subs} subscribers of '
                                   '/camera/image_raw',
                                   throttle_duration_sec=2.0)
            return
        with self._lock:
            item = self._queue.popleft() if self._queue else None
            ended = self._ended and not self._queue
            self._space.notify()
        if item is None:
            if ended and self._exit_at_end and not self.done:
                self.get_logger().info(f'end of input {self._source_name}: exiting')
                self.done = True
            return
        frame, stamp = item
        stamp = stamp if stamp is not None else self.get_clock().now()
        header = Header(stamp=stamp.to_msg(), frame_id=self._frame_id)
        h, w = frame.shape[:2]
        intr = (self._intr_file.scaled_to(w, h) if self._intr_file is not None
                else Intrinsics.from_focal(w, h, self._focal))
        self._image_pub.publish(bgr_to_image(frame, header))
        if self._jpeg_pub is not None:
            self._jpeg_pub.publish(bgr_to_compressed(frame, header, self._jpeg))
        self._info_pub.publish(intrinsics_to_camera_info(intr, header))
        self._published += 1

    def _publish_diagnostics(self) -> None:
        with self._lock:
            error, ended, age = self._error, self._ended, time.monotonic() - self._last_grab
        st = DiagnosticStatus(name='headchair_vision: camera', hardware_id=self._source_name)
        if error:
            st.level, st.message = DiagnosticStatus.ERROR, error
        elif ended:
            st.level, st.message = DiagnosticStatus.OK, 'end of input'
        elif age > self._stall_s:
            st.level, st.message = DiagnosticStatus.ERROR, f'no frame for {age:.1f} s'
        else:
            st.level, st.message = DiagnosticStatus.OK, 'streaming'
        if st.level == DiagnosticStatus.ERROR:
            self.get_logger().error(f'camera {self._source_name}: {st.message}',
                                    throttle_duration_sec=5.0)
        st.values = [KeyValue(key='frames_published', value=str(self._published)),
                     KeyValue(key='seconds_since_frame', value=f'{age:.3f}')]
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                                               status=[st]))

    def destroy_node(self) -> None:
        self._stop.set()
        with self._lock:
            self._space.notify_all()
        self._thread.join(timeout=2.0)
        self._source.close()
        super().destroy_node()


def main(args=None) -> None:
    """Run camera_node until shutdown or, with exit_at_end, the end of the input."""
    run('camera_node', CameraNode, args)


if __name__ == '__main__':
    main()
