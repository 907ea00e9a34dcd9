"""What ``./run.sh --input X`` is: webcam, video, image folder, bag, or the rendered demo.

Run as ``python -m headchair_sim.experiments.inputs [X]``: prints ``KIND TOTAL_FRAMES`` (0 when
unknown, e.g. a webcam), and for a bag a third field, the camera topics to replay (comma
separated), for the shell script; or an error naming the problem and exit status 2.
The frame count only feeds the progress bar; it never decides when the run ends.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional, Tuple

from .errors import ExperimentError

__all__ = ['IMAGE_SUFFIXES', 'describe_input']

IMAGE_SUFFIXES = ('.png', '.jpg', '.jpeg', '.bmp', '.pgm', '.ppm', '.tif', '.tiff')
IMAGE_TOPIC = '/camera/image_raw'
INFO_TOPIC = '/camera/camera_info'


def _render_frames(fps: float) -> int:
    try:
        from headchair_vision.core.sequences import sequence
    except ImportError:
        return 0
    return len(sequence('driving', fps))


def _video_frames(path: Path) -> int:
    import cv2
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise ExperimentError(f'cannot open video {path}')
        return max(0, int(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
    finally:
        cap.release()


def _bag_camera(path: Path) -> Tuple[int, List[str]]:
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    try:
        with Reader(path) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
    except (ReaderError, OSError) as exc:
        raise ExperimentError(f'cannot read bag {path}: {exc}') from None
    if IMAGE_TOPIC not in counts:
        raise ExperimentError(f'bag {path} has no {IMAGE_TOPIC} to replay')
    return counts[IMAGE_TOPIC], [t for t in (IMAGE_TOPIC, INFO_TOPIC) if counts.get(t)]


def describe_input(spec: Optional[str], fps: float = 30.0) -> Tuple[str, int, List[str]]:
    """(kind, total frames, topics to replay) with kind render, webcam, video, folder or bag."""
    if not spec:
        return 'render', _render_frames(fps), []
    if spec.startswith('/dev/video'):
        if not Path(spec).exists():
            raise ExperimentError(f'no camera at {spec} (is it plugged in? ls /dev/video*)')
        return 'webcam', 0, []
    path = Path(spec)
    if not path.exists():
        raise ExperimentError(f'input {spec} does not exist')
    if path.is_dir():
        if (path / 'metadata.yaml').is_file():
            return ('bag', *_bag_camera(path))
        images = [p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
        if not images:
            raise ExperimentError(f'folder {spec} has no images ({", ".join(IMAGE_SUFFIXES)}) '
                                  'and is not a rosbag2 folder')
        return 'folder', len(images), []
    return 'video', _video_frames(path), []


def main(argv: Optional[List[str]] = None) -> int:
    """Print ``KIND TOTAL_FRAMES [TOPICS]`` for the input in the first argument (none: render)."""
    args = sys.argv[1:] if argv is None else argv
    try:
        kind, total, topics = describe_input(args[0] if args else None)
    except ExperimentError as exc:
        print(f'run: {exc}', file=sys.stderr)
        return 2
    print(kind, total, ','.join(topics))
    return 0


if __name__ == '__main__':
    sys.exit(main())
