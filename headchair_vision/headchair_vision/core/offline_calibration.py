"""Which neutral and which head geometry headchair_estimate uses (its pre-passes).

The neutral is the protocol a user is told, "look straight ahead when the recording starts"
(``first``), a frame the user names, a saved calibration, the calibration vision_node recorded
into a bag, or the old steadiest-window heuristic (``auto``). Geometry: a calibration that was
measured by a turn keeps its own; otherwise the whole input's eye track refines ρ = pivot / IPD
(core.geometry), and the configured geometry stays when the motion does not constrain it.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
from typing import Callable, Iterable, List, Optional, Tuple

import cv2
import numpy as np

from .calibration import Calibration
from .errors import FrameError, VisionError
from .geometry import MEASURED_SOURCES, HeadGeometry, refine_over_track
from .haar import HaarFaceLocalizer
from .inputs import OfflineFrame, is_bag
from .iris import iris_pair, neutral_irises
from .pipeline import FrameProcessor, ProcessorConfig
from .tracking import EyeStatus

CALIBRATION_TOPIC = '/headchair/vision/calibration'
CALIBRATION_TYPE = 'headchair_msgs/msg/VisionCalibration'
NEUTRAL_MODES = ('first', 'auto', 'recorded')
GEOMETRY_MODES = ('auto', 'refine', 'assumed')
EYE_POINT_MODES = ('auto', 'template', 'iris')
REFINE_PASSES = 2
IRIS_TIE = 0.9       # residuals within this ratio of each other: the fits cannot tell
NEUTRAL_WITHIN_S = 1.5       # --neutral first: eyes found at most this long after the face
#                              (or into the input, when its first frame shows a face)
NEUTRAL_HOLD_S = 0.3         # ... and, found after the face's first frame, held this long
START_SLACK_S = 0.15         # ... or found later than this into the input, held as long

KFor = Callable[[np.ndarray], np.ndarray]


@dataclasses.dataclass(frozen=True)
class NeutralSpec:
    """A parsed ``--neutral``: mode first/auto/recorded/frame/file, with its frame or path."""

    mode: str
    frame: int = -1
    path: str = ''

    @classmethod
    def parse(cls, text: Optional[str], input_path: str) -> 'NeutralSpec':
        """None: the recorded calibration of a bag that holds one, else the neutral protocol."""
        if text is None:
            return cls('recorded') if recorded_calibrations(input_path) else cls('first')
        if text in NEUTRAL_MODES:
            return cls(text)
        if text.isdigit():
            return cls('frame', frame=int(text))
        if text.endswith('.npz'):
            return cls('file', path=text)
        raise VisionError(f'--neutral {text!r}: expected first, auto, recorded, a frame index '
                          'or a .npz calibration file')


def _measured(res) -> bool:
    return res.right_status == EyeStatus.MEASURED and res.left_status == EyeStatus.MEASURED


@dataclasses.dataclass
class _Scan:
    """What one pass over the input found: the calibration, its frames, the first face."""

    cal: Optional[Calibration]
    index_of: dict
    first_face: Optional[float]
    off_axis: int = 0         # measured pairs not either side of the face's centre line
    first_frame: Optional[float] = None   # the input's first frame (s)
    face_at_start: bool = False           # a Haar face on the input's first frame

    @property
    def late_s(self) -> float:
        """Seconds from the first face to the first neutral frame (0 when unknown)."""
        if self.cal is None or not self.cal.stamps or self.first_face is None:
            return 0.0
        return self.cal.stamps[0] - self.first_face

    def doubtful(self, within_s: float) -> Optional[str]:
        """Why this neutral may not be the protocol's straight-ahead look, or None.

        Found long after the face; or found after the face's first frame and not held: the
        eyes moved on the very next frames. A user told to look straight ahead holds still;
        a head whose eyes the template found only while it was turning does not (measured:
        messi_b, eyes first found 1.2 s in, on one frame of a 5° turn: every estimate 5.7°
        off, 10 frames valid > 10°). On the face's first frame one frame is enough (a sweep
        that starts right after it), but only at the input's start: the pipeline counts a face
        only once it has eyes or a Haar face (a skin region without either is dropped), so its
        "first frame" is wherever the template first fits, mid-turn as well (measured: messi_b
        behind glasses on a wide-angle camera, a 19.7 px pair for 28 px between the irises,
        taken 1.5 s in at 18.7° of a turn: 10 frames valid > 10° off, one 20° with the sign
        wrong).
        """
        late = self.late_s
        if late > within_s:
            return f'both eyes first found {late:.1f} s after the face, later than {within_s:g} s'
        stamps = self.cal.stamps if self.cal is not None else ()
        held = bool(stamps) and stamps[-1] - stamps[0] >= NEUTRAL_HOLD_S
        if late > 0.0 and stamps and not held:
            return (f'both eyes first found {late:.1f} s after the face and not held still '
                    f'for {NEUTRAL_HOLD_S:g} s ({len(stamps)} frame(s))')
        into = stamps[0] - self.first_frame if stamps and self.first_frame is not None else 0.0
        if into > within_s and self.face_at_start:
            # A held neutral far into an input whose first frame shows a face is a hold of the
            # motion, not the start (measured: messi_b in glasses on a wide angle, a pair 20 px
            # above the irises found 5.6 s in on a 12° nod: 30 frames valid > 10° off).
            return (f'both eyes first found {into:.1f} s into the input, later than '
                    f'{within_s:g} s, though a face was in view on its first frame')
        if into > START_SLACK_S and not held:
            return (f'both eyes first found {into:.1f} s into the input and not held still '
                    f'for {NEUTRAL_HOLD_S:g} s ({len(stamps)} frame(s))')
        return None


def _scan(frames: Iterable[OfflineFrame], config: ProcessorConfig, k_for: KFor,
          spec: NeutralSpec, window: int,
          seed: Optional[Calibration] = None) -> _Scan:
    """One pass until the neutral ``spec`` asks for; ``seed``: acquire with its templates."""
    rule = 'auto' if spec.mode == 'auto' else 'first'
    proc = FrameProcessor(dataclasses.replace(config, auto_calibrate=spec.mode != 'frame',
                                              neutral=rule))
    if seed is not None:
        proc.seed_templates((seed.right_template, seed.left_template), seed.eye_distance_px)
    index_of, first_face, first_frame, face_at_start = {}, None, None, False
    for f in frames:
        if spec.mode == 'auto' and f.index >= window:
            break
        if f.frame is None:
            continue
        index_of[f.stamp_s] = f.index
        if first_frame is None:
            first_frame, face_at_start = f.stamp_s, _haar_face_on(f.frame)
        res = proc.process(f.frame, f.stamp_s, k_for(f.frame))
        if first_face is None and res.face_found:
            first_face = f.stamp_s
        if spec.mode == 'frame' and f.index == spec.frame:
            if not _measured(res):
                raise VisionError(f'--neutral {spec.frame}: both eyes are not measured on that '
                                  'frame')
            try:
                proc.calibrate_now()
            except FrameError as exc:
                raise VisionError(f'--neutral {spec.frame}: {exc}') from None
            break
        if spec.mode != 'frame' and proc.calibration is not None:
            break
    cal = proc.calibration
    if cal is None and spec.mode in ('auto', 'first'):
        cal = proc.fallback_calibration()
    return _Scan(cal, index_of, first_face, proc.off_axis_pairs, first_frame, face_at_start)


def _haar_face_on(frame: np.ndarray) -> bool:
    """Whether the Haar cascade finds a face on ``frame`` as shot (BGR or grey).

    The pipeline counts a face only once it has eyes or a Haar face on the equalized image, so
    its first face says little about when the user came into view; the cascade on the raw
    grey frame finds the head on the first frame of every face and camera of the
    ground-truth sets.
    """
    gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    return HaarFaceLocalizer().locate(gray) is not None


def find_neutral(frames_of: Callable[[], Iterable[OfflineFrame]], config: ProcessorConfig,
                 k_for: KFor, spec: NeutralSpec, window: int,
                 within_s: float = NEUTRAL_WITHIN_S) -> Tuple[Optional[Calibration], str]:
    """Pass 1: the calibration ``spec`` asks for and a line saying which frames it used.

    ``first`` trusts the protocol only while it can hold: a user looks straight ahead when the
    recording starts, not for ever. When the generic template finds the eyes only more than
    ``within_s`` after the face (a face it does not fit), the head may already be turning
    (measured: messi_b in front of a skin-coloured wall, eyes found 2.4 s in on a 10° hold:
    every valid frame 10° off). The input is then scanned again from the start with templates
    cut from the user's own eyes on that late frame, which find them far better; if that puts
    the neutral within ``within_s`` of the face, it is used, else no neutral is taken and
    nothing is estimated.
    """
    if spec.mode == 'file':
        cal = Calibration.load(pathlib.Path(spec.path))
        return cal, f'neutral from {spec.path}: {cal.describe()}'
    if spec.mode == 'recorded':
        return None, 'neutral: the calibration(s) recorded on ' + CALIBRATION_TOPIC
    scan = _scan(frames_of(), config, k_for, spec, window)
    if scan.cal is None and scan.off_axis:
        return None, (f'neutral ({spec.mode}): both eyes measured on {scan.off_axis} frame(s), '
                      "never either side of the face's centre line (a glasses rim, a brow end "
                      'or the nose bridge taken for an eye?), so no neutral is taken and '
                      'nothing is estimated; name a neutral frame (--neutral FRAME) or a '
                      'calibration file')
    if scan.cal is None:
        return None, f'neutral ({spec.mode}): no frame with both eyes found'
    how = ''
    why = scan.doubtful(within_s) if spec.mode == 'first' else None
    if why is not None:
        again = _scan(frames_of(), config, k_for, spec, window, seed=scan.cal)
        # The face came into view when the first pass saw it (a doubtful neutral has a first
        # face), whether or not this pass counts it before its eyes (a skin region without
        # eyes or a Haar face is dropped): measured, messi_b behind glasses on the noisy
        # camera, whose second pass saw its face only with the neutral, 2.2 s in on a 10° hold:
        # 36 frames valid > 10° off.
        again.first_face = min(t for t in (scan.first_face, again.first_face) if t is not None)
        still = 'no neutral' if again.cal is None else again.doubtful(within_s)
        if still is not None:
            return None, (f"neutral (first): {why}; with templates of the user's own eyes, "
                          f'{still}: the head may no longer be straight ahead, so no '
                          'neutral is taken and nothing is estimated; name a neutral frame '
                          '(--neutral FRAME) or a calibration file')
        how = f" (the generic template: {why}; found again with the user's own)"
        scan = again
    cal = scan.cal
    frames_used = sorted(scan.index_of[s] for s in cal.stamps if s in scan.index_of)
    if spec.mode == 'frame':
        frames_used = [spec.frame]
    span = (f'frame {frames_used[0]}' if len(frames_used) == 1 else
            f'frames {frames_used[0]}-{frames_used[-1]} ({len(frames_used)} averaged)'
            ) if frames_used else 'unknown frames'
    return cal, f'neutral ({spec.mode}): {span}, {cal.describe()}{how}'


def eye_track(frames: Iterable[OfflineFrame], config: ProcessorConfig, k_for: KFor,
              cal: Calibration) -> Tuple[List[tuple], Optional[np.ndarray]]:
    """Every measured eye pair of the input that passed the verdict, and the intrinsics.

    Each entry: right eye, left eye (the template matches) and their iris centres (or None).

    The frames the verdict refused (a head shifted sideways out of the frame, a lock on a brow)
    are the ones no head geometry explains; with them in, the least-squares fit of ρ ran to the
    edge of its range on 4 of the 5 mixed sequences of the multi-face test set and the assumed
    geometry stayed. Without them it fits messi's tracked pair (7 px narrower than its irises at
    640x480): MAE 0.80° → 0.49°.
    """
    proc = FrameProcessor(dataclasses.replace(config, auto_calibrate=False), calibration=cal)
    track, k = [], None
    for f in frames:
        if f.frame is None:
            continue
        k = k_for(f.frame)
        res = proc.process(f.frame, f.stamp_s, k)
        if res.face_found and _measured(res) and not res.implausible:
            irises = res.irises if res.irises is not None else \
                iris_pair(proc.last_gray, res.right_eye, res.left_eye)
            track.append((res.right_eye.copy(), res.left_eye.copy(), irises))
    return track, k


@dataclasses.dataclass(frozen=True)
class GeometryChoice:
    """What pass 2 uses: the geometry (None: the configured one), the eye point, and why."""

    geometry: Optional[HeadGeometry]
    eye_point: str
    note: str


def better_eye_point(iris_fit: HeadGeometry, template_fit: HeadGeometry,
                     prior_ratio: float) -> str:
    """'iris' or 'template': the set the rigid model explains clearly better, else the likelier.

    Where the residuals are within IRIS_TIE of each other the data cannot choose, yet the two
    ratios can differ a lot (messi_b behind its glasses: 1.23 from the irises, 1.45 from the
    matches, true 1.59; β_p max 9.7° on the irises, 3.2° on the matches). There the ratio nearer
    the assumed head's is the likelier (test set: astro_b 1.53 / 1.47 and astro_c 1.52 / 2.17
    keep their irises, the astronaut's sweep 1.41 / 1.54 its matches).
    """
    low, high = sorted((iris_fit.residual_px, template_fit.residual_px))
    if low < IRIS_TIE * high:
        return 'iris' if iris_fit.residual_px < template_fit.residual_px else 'template'
    nearer = abs(iris_fit.ratio - prior_ratio) < abs(template_fit.ratio - prior_ratio)
    return 'iris' if nearer else 'template'


def choose_geometry(mode: str, cal: Calibration, config: ProcessorConfig,
                    track_of: Callable[[Calibration], Tuple[list, Optional[np.ndarray]]],
                    eye_point: str = 'auto') -> GeometryChoice:
    """The geometry and the eye point pass 2 uses, with a line saying why.

    ``eye_point`` 'auto' fits the geometry to both point sets of the same track, the template
    matches and the iris centres inside them (core.iris), and keeps the set the rigid two-eye
    model explains clearly better (better_eye_point: where the residuals are alike, the set
    whose ratio is nearer the assumed head's). Where the
    refinement lands on an iris it follows the eyeball and fits better (multi-face geometry
    cases: 0.6-0.7 of the matches' residual); on lashes and lid shadow (messi's slit eyes at
    640x480, the brows messi_b is tracked on) it jitters and fits worse (1.14-1.2 times).
    Where both fit about alike, no fit residual can settle between two geometries that can
    differ (astro_b: ρ 1.53 from the irises, 1.47 from the matches, true 1.59).
    """
    if mode not in GEOMETRY_MODES:
        raise VisionError(f'--geometry must be one of {GEOMETRY_MODES}, not {mode!r}')
    if eye_point not in EYE_POINT_MODES:
        raise VisionError(f'--eye-point must be one of {EYE_POINT_MODES}, not {eye_point!r}')
    assumed = HeadGeometry(config.eye_distance_mm, config.pivot_behind_mm)
    fixed = config.eye_point if eye_point == 'auto' else eye_point
    if mode == 'assumed':
        return GeometryChoice(assumed, fixed, f'geometry: {assumed.describe()}')
    if mode == 'auto' and cal.geometry is not None and cal.geometry.source in MEASURED_SOURCES:
        return GeometryChoice(cal.geometry, fixed,
                              f'geometry of the calibration: {cal.geometry.describe()}')
    base = cal.geometry or assumed
    fitted, frames, kept, k_kept, dropped, refused = None, -1, [], None, '', ''
    rival = None      # the template fit the irises must beat, kept when it was dropped
    # The eye track depends on the geometry it is measured under: the templates are
    # foreshortened for β and the verdict judges β. So the first fit, made on a track measured
    # with the assumed geometry, is refitted once on the track its own geometry gives (measured
    # on the multi-face test set: pivot 80 mm fitted 1.14 -> 1.19, true 1.27, max 3.15° -> 2.2°;
    # a third pass changed no β_p MAE by more than 0.14°). A fit under which fewer frames are
    # tracked and pass the verdict than under the geometry it came from is not the user's: it
    # is dropped (seen on astro_c at 640x480 in a trial: ρ 2.24 from a track whose fitted turn
    # reached only ±13.5° of the true ±20°; its own track lost the +20° hold, 76 -> 71 frames).
    for _ in range(REFINE_PASSES):
        track, k = track_of(cal.with_geometry(fitted or base))
        if len(track) < frames:
            dropped = (f'; the fitted one tracked {frames - len(track)} frame(s) fewer than '
                       'it, so it was dropped')
            rival, fitted = fitted, None
            break
        frames, kept, k_kept = len(track), track, k
        again, refused = refine_over_track(track, k, (cal.right_eye, cal.left_eye),
                                           base.eye_distance_mm)
        if again is None:
            break
        fitted = again
    rival = fitted or rival
    iris_fit, iris_refused = None, 'no iris fit'
    # Under auto the irises are fitted only where the matches gave a fit (theirs alone can pass
    # the turn check by the very small ρ that inflates their turn); --eye-point iris asks anyway.
    if eye_point == 'iris' or (eye_point == 'auto' and rival is not None):
        irises = [t[2] for t in kept if t[2] is not None]
        neutral = neutral_irises(cal.right_eye, cal.left_eye,
                                 (cal.right_template, cal.left_template), cal.eye_distance_px)
        iris_fit, iris_refused = refine_over_track(irises, k_kept, neutral, base.eye_distance_mm)
    point, why = fixed, ''
    if eye_point == 'auto' and iris_fit is not None and rival is not None:
        # the prior: the assumed head, or its face-width lever for a narrow neutral pair
        point = better_eye_point(iris_fit, rival, base.ratio)
        template_res = (f'{rival.residual_px:.2f} px, ratio {rival.ratio:.3f}'
                        f'{"" if fitted is not None else ", dropped"}')
        why = (f'; eye point {point} (fit residual: irises {iris_fit.residual_px:.2f} px, '
               f'ratio {iris_fit.ratio:.3f}; template matches {template_res})')
    elif eye_point == 'auto' and rival is None:
        why = f'; eye point {point} (the irises are fitted only where the matches gave a fit)'
    elif eye_point == 'auto':
        why = f'; eye point {point} (the irises gave no fit)'
    chosen = iris_fit if point == 'iris' else fitted
    if chosen is None:
        if dropped:
            return GeometryChoice(None, point, f'geometry: {base.describe()}{dropped}{why}')
        reason = iris_refused if point == 'iris' else refused
        return GeometryChoice(None, point, (
            f'geometry: {base.describe()}; not fitted to the input: {reason}{why}'))
    return GeometryChoice(chosen, point, f'geometry: {chosen.describe()}{why}')


def recorded_calibrations(path: str) -> List[Tuple[float, Calibration]]:
    """(stamp s, calibration) of every calibrated message on the bag's calibration topic."""
    if not (os.path.isdir(path) and is_bag(path)):
        return []
    from rosbags.highlevel import AnyReader
    from rosbags.highlevel.anyreader import AnyReaderError

    from .calibration_msg import calibration_from_fields
    try:
        with AnyReader([pathlib.Path(path)]) as reader:
            conns = [c for c in reader.connections if c.topic == CALIBRATION_TOPIC]
            if not conns:                # (no connections would mean: every message)
                return []
            out = []
            for conn, t_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                cal = calibration_from_fields(msg)
                if cal is not None:
                    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                    out.append((stamp or t_ns * 1e-9, cal))
            return out
    except (AnyReaderError, OSError, KeyError) as exc:
        raise VisionError(f'cannot read {CALIBRATION_TOPIC} from {path}: {exc}') from None


def main(argv: Optional[List[str]] = None) -> int:
    """``python -m ...offline_calibration BAG OUT.npz``: save the bag's first recorded calibration.

    Exit 0 when one was written (./run.sh then starts vision_node with it), 1 when the bag
    holds none, 2 on an unreadable bag.
    """
    import sys
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print('usage: python -m headchair_vision.core.offline_calibration BAG OUT.npz',
              file=sys.stderr)
        return 2
    try:
        recorded = recorded_calibrations(args[0])
    except VisionError as exc:
        print(exc, file=sys.stderr)
        return 2
    if not recorded:
        return 1
    recorded[0][1].save(pathlib.Path(args[1]))
    print(f'{args[1]}: {recorded[0][1].describe()}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
