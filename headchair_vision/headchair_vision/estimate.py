"""headchair_estimate: head angles of every frame of a video, image folder or rosbag2 folder.

Runs the same core as vision_node, in-process, and writes one CSV row per input frame:
``frame,stamp_s,alpha_deg,beta_p_deg,beta_f_deg,beta_deg,eyes_detected,face_detected``.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
from typing import Dict, Iterable, List, Optional, Protocol

import numpy as np
import yaml
from tqdm import tqdm

from .core.calibration import Calibration
from .core.errors import SourceError, VisionError
from .core.flow_processor import FlowProcessorConfig
from .core.flow_stage import FlowFusionStage
from .core.inputs import OfflineFrame, count_frames, read_input
from .core.pipeline import FrameProcessor, FrameResult, ProcessorConfig
from .core.sources import DEFAULT_FOCAL_PER_WIDTH, Intrinsics

COLUMNS = ('frame', 'stamp_s', 'alpha_deg', 'beta_p_deg', 'beta_f_deg', 'beta_deg',
           'eyes_detected', 'face_detected')
NAN = float('nan')

EPILOG = f"""\
CSV columns, one row per input frame, in this order:
  {','.join(COLUMNS)}
  frame          index of the frame in the input (0-based)
  stamp_s        frame time (s): header stamp for bags, container time for videos,
                 index / --fps for folders
  alpha_deg      head pitch alpha, fused (optical flow and the eye fit's absolute pitch)
  beta_p_deg     head yaw from the eye centroids (paper Eq. 20-21, calibrated least squares)
  beta_f_deg     head yaw from optical flow (paper Eq. 22-27, re-anchored to beta_p)
  beta_deg       fused yaw (decentralized Kalman fusion of beta_p and beta_f)
  eyes_detected  1 if both eyes are tracked (measured or Kalman-predicted) on this frame
  face_detected  1 if a face was localized (skin region or Haar cascade) on this frame

Angles are in degrees, REP 103 signs: beta > 0 when the head turns to the user's own left,
alpha > 0 when the head tilts forward; 'nan' where a value is not available on that frame
(no face, no eyes, not yet calibrated, or the flow lost). beta_p_deg: eye geometry (homography);
beta_f_deg: optical flow, re-anchored to beta_p; beta_deg and alpha_deg: decentralized Kalman
fusion of both (the same code as vision_node + fusion_node); a gap over 0.2 s without any
estimate gives nan, never a held value.

Calibration: beta_p is measured from the user's neutral (frontal) pose. The first steady
frames (both eyes measured, each within max(0.6 px, 2 % of the eye distance) of its median
for 15 frames) within the first --calibration-window frames are taken as neutral; if none is
that steady, the stillest 15-frame stretch there is used. The whole input is then processed
again from frame 0 with that calibration, so early frames get estimates too. If the eyes are
never found in that window, calibration happens later, online, and earlier rows stay nan.

Intrinsics: --focal-px / --cx / --cy; without them f = {DEFAULT_FOCAL_PER_WIDTH} * image width
(about 56 deg horizontal field of view) and the principal point at the image centre. beta_p
depends on the focal length only through perspective (the eye-midpoint shift scales with f/Z
and Z is measured in the same pixels), so a wrong focal length changes it very little.

--params FILE: YAML with vision_node's parameters (either the ROS params-file layout
'/**: {{ros__parameters: {{...}}}}' or a flat mapping), e.g. localizer: haar,
eye_distance_mm: 60, pivot_behind_mm: 90, min_correlation: 0.5.
"""


class ColumnEstimator(Protocol):
    """One stage that fills CSV columns from a frame (the optical-flow stage plugs in here)."""

    def columns(self, frame: np.ndarray, stamp: float, k: np.ndarray,
                vision: FrameResult) -> Dict[str, float]:
        ...


def load_params(path: Optional[str]) -> ProcessorConfig:
    """ProcessorConfig from a YAML params file (ROS layout or flat); unknown keys are ignored."""
    if not path:
        return ProcessorConfig()
    try:
        with open(path) as f:
            doc = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise VisionError(f'cannot read params {path}: {exc}') from None
    if not isinstance(doc, dict):
        raise VisionError(f'params {path}: expected a mapping')
    for value in list(doc.values()):
        if isinstance(value, dict) and 'ros__parameters' in value:
            doc = value['ros__parameters']
            break
    fields = {f.name for f in dataclasses.fields(ProcessorConfig)}
    try:
        return ProcessorConfig(**{k: v for k, v in doc.items() if k in fields})
    except (TypeError, ValueError) as exc:
        raise VisionError(f'params {path}: {exc}') from None


def _fmt(v: float) -> str:
    return 'nan' if not math.isfinite(v) else f'{v:.4f}'


def intrinsics_for(frame: np.ndarray, args: argparse.Namespace) -> np.ndarray:
    h, w = frame.shape[:2]
    return Intrinsics.from_focal(w, h, args.focal_px or 0.0, args.cx, args.cy).k


def find_calibration(frames: Iterable[OfflineFrame], config: ProcessorConfig,
                     args: argparse.Namespace, window: int) -> Optional[Calibration]:
    """Pass 1: the first steady frontal window, else the stillest one, within ``window`` frames."""
    proc = FrameProcessor(dataclasses.replace(config, auto_calibrate=True))
    for f in frames:
        if f.index >= window:
            break
        if f.frame is not None:
            proc.process(f.frame, f.stamp_s, intrinsics_for(f.frame, args))
            if proc.calibration is not None:
                return proc.calibration
    return proc.fallback_calibration()


def run(args: argparse.Namespace, extra: Optional[List[ColumnEstimator]] = None) -> int:
    """Process the input; ``extra`` stages fill more columns (default: flow + fusion)."""
    config = load_params(args.params)
    if extra is None:
        extra = [FlowFusionStage(FlowProcessorConfig.matching(config))]
    pre = find_calibration(read_input(args.input, args.topic, args.fps), config, args,
                           args.calibration_window) if config.auto_calibrate else None
    proc = FrameProcessor(dataclasses.replace(config,
                                              auto_calibrate=config.auto_calibrate and pre is None),
                          calibration=pre)
    total = None if args.quiet else count_frames(args.input)
    with open(args.csv, 'w', newline='') as out, \
            tqdm(total=total, unit=' frames', disable=args.quiet, file=sys.stderr,
                 mininterval=0.5) as progress:
        writer = csv.writer(out)
        writer.writerow(COLUMNS)
        for f in read_input(args.input, args.topic, args.fps):
            row = {'alpha_deg': NAN, 'beta_p_deg': NAN, 'beta_f_deg': NAN, 'beta_deg': NAN,
                   'eyes_detected': 0, 'face_detected': 0}
            if f.frame is not None:
                k = intrinsics_for(f.frame, args)
                res = proc.process(f.frame, f.stamp_s, k)
                row['beta_p_deg'] = math.degrees(res.beta_p) if res.valid else NAN
                row['eyes_detected'] = int(res.eyes_found)
                row['face_detected'] = int(res.face_found)
                for stage in extra:
                    row.update(stage.columns(f.frame, f.stamp_s, k, res))
            elif f.error:
                progress.write(f'frame {f.index}: {f.error}', file=sys.stderr)
            writer.writerow([f.index, f'{f.stamp_s:.6f}', _fmt(row['alpha_deg']),
                             _fmt(row['beta_p_deg']), _fmt(row['beta_f_deg']),
                             _fmt(row['beta_deg']), row['eyes_detected'], row['face_detected']])
            progress.update(1)
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='headchair_estimate', description=__doc__.split('\n\n')[0],
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('input', help='video file, folder of images (name order) or rosbag2 folder')
    p.add_argument('--csv', required=True, help='output CSV path (columns below)')
    p.add_argument('--focal-px', type=float, default=None,
                   help=f'focal length in px (default {DEFAULT_FOCAL_PER_WIDTH} x image width)')
    p.add_argument('--cx', type=float, default=None,
                   help='principal point x in px (default: width/2)')
    p.add_argument('--cy', type=float, default=None,
                   help='principal point y in px (default: height/2)')
    p.add_argument('--params', default=None, help="YAML with vision_node's parameters (see below)")
    p.add_argument('--topic', default='',
                   help='image topic of a bag (default: its only image topic)')
    p.add_argument('--fps', type=float, default=30.0, help='frame rate of an image folder (stamps)')
    p.add_argument('--calibration-window', type=int, default=150,
                   help='frames searched for the neutral pose before the main pass (default 150)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def main(argv: Optional[List[str]] = None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(args)
    except (SourceError, VisionError) as exc:
        print(f'headchair_estimate: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
