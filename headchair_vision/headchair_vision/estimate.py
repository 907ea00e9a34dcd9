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
from typing import Dict, Iterable, List, Optional, Protocol, Tuple

import numpy as np
import yaml
from tqdm import tqdm

from .core.calibration import Calibration
from .core.errors import SourceError, VisionError
from .core.flow_processor import FlowProcessorConfig
from .core.flow_stage import FlowFusionStage
from .core.inputs import OfflineFrame, count_frames, read_input
from .core.lookahead import LookaheadConfirmation
from .core.offline_calibration import (CALIBRATION_TOPIC, EYE_POINT_MODES, GEOMETRY_MODES,
                                       NEUTRAL_WITHIN_S, NeutralSpec, choose_geometry,
                                       eye_track, find_neutral, recorded_calibrations)
from .core.pipeline import FrameProcessor, FrameResult, ProcessorConfig
from .core.plausibility import PlausibilityConfig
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
  alpha_deg      head pitch alpha, fused (decentralized Kalman filter of the eye fit's
                 absolute pitch and the optical-flow pitch, as fusion_node)
  beta_p_deg     head yaw beta_p from the two eye centroids (paper section 2.1.1: Eq. 17-19
                 solved by least squares about a neck pivot, with the neutral and the
                 geometry below); nan before a neutral exists or without both eyes
  beta_f_deg     head yaw beta_f from optical flow (paper section 2.2, rotation about the same
                 pivot), re-anchored to beta_p while the eyes are measured
  beta_deg       fused yaw (the same filter as alpha_deg: beta_p and beta_f)
  eyes_detected  1 if both eyes are tracked (measured or Kalman-predicted) on this frame
  face_detected  1 if a face was localized (skin region or Haar cascade) on this frame

Angles are in degrees, REP 103 signs: beta > 0 when the head turns to the user's own left,
alpha > 0 when the head tilts forward; 'nan' where a value is not available on that frame
(no face, no eyes, no neutral yet, or the flow lost); a gap over 0.2 s without any estimate
gives nan in the fused columns, never a held value. A fresh eye track (the eyes found again)
is reported by vision_node only from its second plausible frame; here its first frame is
written too when the next one confirms it and agrees within 2 deg (beta_deg = beta_p_deg and
alpha_deg = the eye fit's pitch on that frame, where the fusion restarts), else nan as live.

Neutral (--neutral): every angle is measured from the user's neutral pose. The protocol a user
is told is "look straight ahead when the recording starts": 'first' takes the first frame with
a face and both eyes measured and averages it with the following frames only while each eye
stays within max(0.6 px, 2 % of the eye distance) of their mean (at most 15 frames). If the
generic eye template found those eyes only more than --neutral-within seconds after the face,
or after the face's first frame on a head that did not hold still for 0.3 s, the head may
already be turning: the input is scanned again from the start with templates cut from the
user's own eyes on that frame, and if that does not find them on the face's first frame or on
a hold within --neutral-within either, no neutral is taken and nothing is estimated (it says
so on stderr). A frame
index takes that frame alone; FILE.npz a calibration saved with --save-calibration; 'recorded'
the calibration vision_node published on {CALIBRATION_TOPIC} (recorded by
headchair_record; a later recalibration applies from its stamp on); 'auto' the first steady
15-frame window within --calibration-window frames, else the stillest one (it picks a sweep's
extremes: only for inputs that do not follow the protocol). The frames used are logged on
stderr. The whole input is then processed from frame 0 with that neutral.

Geometry (--geometry): beta_p depends on the head through the ratio of the pivot distance to
the inter-pupillary distance. 'auto' uses a calibration's own geometry when a calibration turn
measured it, else fits the ratio to the input's own eye track (the frames that passed the
plausibility verdict; the eye distance shrinks as cos beta while the eye midpoint moves by
pivot * sin beta; it needs a turn past 10 deg both ways), measured again under that fit and
refitted once, else keeps eye_distance_mm / pivot_behind_mm (63 / 100 mm), with the pivot
lengthened when the neutral eye pair is narrower than 0.40 of the face's width on both the skin
outline and the Haar face (points inside the pupils: 'face width'). The choice is logged.
With --eye-point auto the same track is fitted twice, on the centres of the eye-template
matches and on the iris centres inside them; the irises (the points the two-eye model is
about) are kept when their fit residual is clearly the smaller (else their refinement sat on
lashes, lid shadow or a glasses rim, not an iris); where the two residuals are within 10 %
the fit whose ratio is nearer the assumed head's is kept. beta_p uses the points kept. The
residuals and the choice are logged.

Intrinsics: --focal-px / --cx / --cy; without them f = {DEFAULT_FOCAL_PER_WIDTH} * image width
(about 56 deg horizontal field of view) and the principal point at the image centre. beta_p
depends on the focal length only through perspective (the eye-midpoint shift scales with f/Z
and Z is measured in the same pixels), so a wrong focal length changes it very little.

--params FILE: YAML with vision_node's parameters (either the ROS params-file layout
'/**/vision_node: {{ros__parameters: {{...}}}}' or a flat mapping), e.g. localizer: haar,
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
    plausible = {k[len('plausible_'):]: v for k, v in doc.items() if k.startswith('plausible_')}
    try:
        return ProcessorConfig(**{k: v for k, v in doc.items() if k in fields},
                               plausibility=PlausibilityConfig(**plausible))
    except (TypeError, ValueError) as exc:
        raise VisionError(f'params {path}: {exc}') from None


def _fmt(v: float) -> str:
    return 'nan' if not math.isfinite(v) else f'{v:.4f}'


def intrinsics_for(frame: np.ndarray, args: argparse.Namespace) -> np.ndarray:
    h, w = frame.shape[:2]
    return Intrinsics.from_focal(w, h, args.focal_px or 0.0, args.cx, args.cy).k


def calibrate(args: argparse.Namespace, config: ProcessorConfig
              ) -> Tuple[Optional[Calibration], List[Tuple[float, Calibration]], ProcessorConfig]:
    """The pre-passes: the neutral (--neutral), then the geometry (--geometry); logs both.

    Returns the calibration to start with, for a bag's recorded calibrations the later ones
    with the stamps from which they apply, and ``config`` with the eye point β_p uses
    (--eye-point) and the geometry the optical flow shares with β_p.
    """
    spec = NeutralSpec.parse(args.neutral, args.input)

    def frames() -> Iterable[OfflineFrame]:
        return read_input(args.input, args.topic, args.fps)

    def k_for(frame: np.ndarray) -> np.ndarray:
        return intrinsics_for(frame, args)

    recorded: List[Tuple[float, Calibration]] = []
    if spec.mode == 'recorded':
        recorded = recorded_calibrations(args.input)
        if not recorded:
            raise VisionError(f'--neutral recorded: {args.input} holds no calibration on '
                              f'{CALIBRATION_TOPIC}')
        cal = recorded.pop(0)[1]
        note = (f'neutral: recorded on {CALIBRATION_TOPIC} ({len(recorded) + 1} message(s)), '
                f'{cal.describe()}')
    else:
        cal, note = find_neutral(frames, config, k_for, spec, args.calibration_window,
                                 args.neutral_within)
    print(f'headchair_estimate: {note}', file=sys.stderr)
    if cal is None:
        return None, [], config
    choice = choose_geometry(args.geometry, cal, config,
                             lambda c: eye_track(frames(), config, k_for, c), args.eye_point)
    print(f'headchair_estimate: {choice.note}', file=sys.stderr)
    cal = cal.with_geometry(choice.geometry or cal.geometry)
    return cal, recorded, _sharing(cal, dataclasses.replace(config, eye_point=choice.eye_point))


def _sharing(cal: Optional[Calibration], config: ProcessorConfig) -> ProcessorConfig:
    """``config`` with the calibration's geometry: the optical flow shares the geometry of β_p."""
    if cal is None or cal.geometry is None:
        return config
    return dataclasses.replace(config, eye_distance_mm=cal.geometry.eye_distance_mm,
                               pivot_behind_mm=cal.geometry.pivot_behind_mm)


def run(args: argparse.Namespace, extra: Optional[List[ColumnEstimator]] = None) -> int:
    """Process the input; ``extra`` stages fill more columns (default: flow + fusion)."""
    config = load_params(args.params)
    cal, recorded, config = calibrate(args, config)
    if args.save_calibration and cal is not None:
        cal.save(args.save_calibration)
    if extra is None:
        extra = [FlowFusionStage(FlowProcessorConfig.matching(config))]
    proc = FrameProcessor(dataclasses.replace(config, auto_calibrate=False), calibration=cal)
    for stage in extra:
        if hasattr(stage, 'cross_check'):        # β_p against β_f before fusing
            stage.cross_check = proc.check_flow
    total = None if args.quiet else count_frames(args.input)
    with open(args.csv, 'w', newline='') as out, \
            tqdm(total=total, unit=' frames', disable=args.quiet, file=sys.stderr,
                 mininterval=0.5) as progress:
        writer = csv.writer(out)
        writer.writerow(COLUMNS)
        held = LookaheadConfirmation()

        def write(rows: List[Dict[str, float]]) -> None:
            for r in rows:
                writer.writerow([r['frame'], f"{r['stamp_s']:.6f}", _fmt(r['alpha_deg']),
                                 _fmt(r['beta_p_deg']), _fmt(r['beta_f_deg']),
                                 _fmt(r['beta_deg']), r['eyes_detected'], r['face_detected']])

        for f in read_input(args.input, args.topic, args.fps):
            row = {'frame': f.index, 'stamp_s': f.stamp_s, 'alpha_deg': NAN, 'beta_p_deg': NAN,
                   'beta_f_deg': NAN, 'beta_deg': NAN, 'eyes_detected': 0, 'face_detected': 0}
            pending = None
            while recorded and recorded[0][0] <= f.stamp_s:       # a later recalibration
                proc.apply_calibration(recorded.pop(0)[1])
            if f.frame is not None:
                k = intrinsics_for(f.frame, args)
                res = proc.process(f.frame, f.stamp_s, k)
                for stage in extra:
                    row.update(stage.columns(f.frame, f.stamp_s, k, res))
                row['beta_p_deg'] = math.degrees(res.beta_p) if res.valid else NAN
                row['eyes_detected'] = int(res.eyes_found)
                row['face_detected'] = int(res.face_found)
                pending = res.pending
            elif f.error:
                progress.write(f'frame {f.index}: {f.error}', file=sys.stderr)
            write(held.push(row, pending))
            progress.update(1)
        write(held.flush())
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
    p.add_argument('--neutral', default=None, metavar='MODE',
                   help="neutral pose: 'first' (the first frame with both eyes, averaged with "
                        'the following ones while the eyes stay put), a frame index, a saved '
                        "calibration FILE.npz, 'recorded' (the bag's calibration topic), 'auto' "
                        '(the steadiest window); default: recorded for a bag that holds one, '
                        'else first')
    p.add_argument('--geometry', default='auto', choices=GEOMETRY_MODES,
                   help="head geometry: 'auto' (the calibration's own if a turn measured it, "
                        "else refined over the input's motion, else assumed, with a longer "
                        "pivot for a neutral pair narrower than the face), 'refine', "
                        "'assumed' (eye_distance_mm / pivot_behind_mm of --params)")
    p.add_argument('--eye-point', default='auto', choices=EYE_POINT_MODES,
                   help="the eye points beta_p is fitted to: 'template' (the centres of the "
                        "eye-template matches), 'iris' (the iris centre inside each match), "
                        "'auto' (whichever of the two the head model fits clearly better over "
                        'the input, else the one nearer the assumed head; with a geometry a '
                        "calibration turn measured, --params' eye_point)")
    p.add_argument('--save-calibration', default=None, metavar='FILE.npz',
                   help='write the calibration used (neutral, templates, geometry)')
    p.add_argument('--neutral-within', type=float, default=NEUTRAL_WITHIN_S, metavar='SECONDS',
                   help='--neutral first: a neutral whose eyes were first found more than this '
                        f'long after the face (default {NEUTRAL_WITHIN_S:g} s) is looked for again '
                        "with the user's own eye templates, else refused (nothing is estimated)")
    p.add_argument('--calibration-window', type=int, default=150,
                   help='frames searched by --neutral auto (default 150)')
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
