"""Scoring headchair_estimate on the multi-face ground truth, as a user runs it.

:func:`evaluate_case` renders a case (core.gt_cases) to a folder of frames, runs the
``headchair_estimate`` command line on it (in this process through its ``main(argv)``, or as the
installed console script with ``subprocess=True``), reads the CSV it wrote (public columns
``beta_p_deg``, ``beta_deg``, ``alpha_deg``) and compares it with the truth. In-process runs also
record the eye positions the tracker reported, for the eye-localisation error against the true
iris centres.

Definitions (per case; :func:`pool` sums the counts and concatenates the errors):
face-visible frame: both true iris centres in the frame and not occluded; no-face frame: neither.
MAE / max of β_p and fused β: over face-visible frames with |β| ≤ 20° that have an estimate.
α sign agreement: over frames with |α| ≥ 5° and an α estimate.
coverage: % of face-visible frames with an estimate; 'in place': the same over the face-visible
frames where the whole head is within 20 mm of its neutral place (the two-eye pivot model reads a
sideways slide of the head as a turn, so the estimator refuses those frames: the split says which
misses are that and which are lost eyes). junk: frames with an estimate while no face is
visible. wrong-valid: frames with an estimate more than 10° off (β_p, β or α). unasked motion:
valid frames on which the kinematic law, fed the estimate instead of the truth, would move the
chair in a way the user's head did not ask: forward (α past the gate's go while the true pitch is
below its stop), or turning more than 3° past the dead zone the other way or while the head is
inside it (3°: the targets' max error, as the gate's 3° between stop and go). An error of 4° near
a threshold can do that, and one of 15° that only stops the chair (α read 0° for a 15° nod) does
not: this count says whether a wrong pose is dangerous. gain: the least-squares slope of the
estimate on the truth (fused β over |β| 5-20°, α over |α| ≥ 5°), the scale error MAE hides: the
kinematic law turns the chair gain times as fast as the head asks (a max of 3° at 20° is a gain
within 1 ± 0.15).
"""
from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import pathlib
import subprocess as sp
import sys
import tempfile
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from .gt_cases import GTCase, written_case

ANGLE_COLUMNS = ('beta_p_deg', 'beta_deg')
# The kinematic law's defaults (headchair_control KinematicParams, deg; a test keeps them equal)
ALPHA_GO_DEG, ALPHA_STOP_DEG, DEAD_ZONE_DEG = 5.0, 2.0, 4.0
GAIN_FROM_DEG = 5.0       # truth angles the gain is read on (below: mostly noise)
TURN_TOL_DEG = 3.0        # past the dead zone: the targets' max error (the α gate's go - stop too)
WRONG_DEG = 10.0
YAW_RANGE_DEG = 20.0
PITCH_SIGN_DEG = 5.0
IN_PLACE_MM = 20.0


@dataclasses.dataclass
class CaseScore:
    """Errors and counts of one case (or a pool of cases)."""

    name: str
    errors: Dict[str, np.ndarray]          # column -> |error| (deg) on scored frames
    covered: Dict[str, int]                # column -> face-visible frames with an estimate
    visible: int
    covered_in_place: Dict[str, int]       # the same, head within IN_PLACE_MM of neutral
    visible_in_place: int
    junk: Dict[str, int]                   # column -> estimates on no-face frames
    no_face: int
    wrong_valid: Dict[str, int]            # column -> estimates > 10° off, any frame
    unasked: Dict[str, int]                # 'forward' / 'turn' -> valid frames moving the chair
    scale_sums: Dict[str, Tuple[float, float]]   # 'beta_deg' / 'alpha_deg' -> Σ est·true, Σ true²
    alpha_agree: int
    alpha_scored: int
    eye_errors: np.ndarray                 # px, both eyes, face-visible frames with eyes
    frames: int

    def mae(self, col: str) -> float:
        e = self.errors[col]
        return float(e.mean()) if e.size else math.nan

    def max(self, col: str) -> float:
        e = self.errors[col]
        return float(e.max()) if e.size else math.nan

    def coverage(self, col: str) -> float:
        return 100.0 * self.covered[col] / self.visible if self.visible else math.nan

    def coverage_in_place(self, col: str) -> float:
        n = self.visible_in_place
        return 100.0 * self.covered_in_place[col] / n if n else math.nan

    @property
    def alpha_sign(self) -> float:
        return self.alpha_agree / self.alpha_scored if self.alpha_scored else math.nan

    def eye_px(self, q: float) -> float:
        return float(np.percentile(self.eye_errors, q)) if self.eye_errors.size else math.nan

    @property
    def junk_total(self) -> int:
        return max(self.junk.values())

    @property
    def wrong_total(self) -> int:
        return max(self.wrong_valid.values())

    @property
    def unasked_total(self) -> int:
        return sum(self.unasked.values())

    def gain(self, col: str) -> float:
        xy, yy = self.scale_sums[col]
        return xy / yy if yy > 0 else math.nan


def scale_sums(truth: Dict[str, np.ndarray], est: Dict[str, np.ndarray]
               ) -> Dict[str, Tuple[float, float]]:
    """Σ est·true and Σ true² of fused β and α over the valid frames the gain is read on."""
    out = {}
    for col, ref, top in (('beta_deg', 'yaw_deg', YAW_RANGE_DEG), ('alpha_deg', 'pitch_deg', 90.0)):
        v, t = est[col], truth[ref]
        m = np.isfinite(v) & (np.abs(t) >= GAIN_FROM_DEG) & (np.abs(t) <= top)
        out[col] = (float((v[m] * t[m]).sum()), float((t[m] ** 2).sum()))
    return out


def _past_dead_zone(beta_deg: np.ndarray) -> np.ndarray:
    """The orientation error the kinematic law turns on (its dead zone removed), deg."""
    return np.sign(beta_deg) * np.maximum(np.abs(beta_deg) - DEAD_ZONE_DEG, 0.0)


def unasked_motion(truth: Dict[str, np.ndarray], est: Dict[str, np.ndarray]) -> Dict[str, int]:
    """Valid frames whose estimate would start the chair forward or turn it unasked."""
    a, pitch = est['alpha_deg'], truth['pitch_deg']
    forward = np.isfinite(a) & (a > ALPHA_GO_DEG) & (pitch < ALPHA_STOP_DEG)
    b = est['beta_deg']
    have = np.isfinite(b)
    e_est, e_true = _past_dead_zone(np.where(have, b, 0.0)), _past_dead_zone(truth['yaw_deg'])
    turn = have & (np.abs(e_est) > TURN_TOL_DEG) & (np.sign(e_est) != np.sign(e_true))
    return {'forward': int(forward.sum()), 'turn': int(turn.sum())}


def read_csv(path: pathlib.Path) -> Dict[str, np.ndarray]:
    """A CSV with a header row as float columns (the truth and estimate files)."""
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@contextlib.contextmanager
def _eye_recorder() -> Iterator[List[List[np.ndarray]]]:
    """Record the eye positions every FrameProcessor reports.

    One list per processor, in the order the processors were first used (the instance holds its
    list: ids are reused).
    """
    from .pipeline import FrameProcessor
    records: List[List[np.ndarray]] = []
    original = FrameProcessor.process

    def process(self, bgr, stamp, k):  # type: ignore[no-untyped-def]
        res = original(self, bgr, stamp, k)
        eyes = np.full(4, np.nan)
        if res.right_eye is not None and res.left_eye is not None and res.eyes_found:
            eyes = np.concatenate([np.ravel(res.right_eye)[:2], np.ravel(res.left_eye)[:2]])
        mine = self.__dict__.get('_gt_eyes')
        if mine is None:
            mine = self.__dict__['_gt_eyes'] = []
            records.append(mine)
        mine.append(eyes)
        return res
    FrameProcessor.process = process
    try:
        yield records
    finally:
        FrameProcessor.process = original


def estimator_argv(case: GTCase, frames: pathlib.Path, out_csv: pathlib.Path,
                   extra: Sequence[str] = ()) -> List[str]:
    """The command line a user types: the frames, the frame rate and the camera's intrinsics."""
    k = case.scene.camera.camera_matrix
    return [str(frames), '--csv', str(out_csv), '--fps', f'{case.fps:g}',
            '--focal-px', f'{k[0, 0]:g}', '--cx', f'{k[0, 2]:g}', '--cy', f'{k[1, 2]:g}',
            '--quiet', *extra]


def run_estimator(case: GTCase, frames: pathlib.Path, out_csv: pathlib.Path,
                  extra: Sequence[str] = (), subprocess: bool = False) -> Optional[np.ndarray]:
    """Run headchair_estimate; in-process runs return the tracked eyes (frames x 4, NaN: none)."""
    argv = estimator_argv(case, frames, out_csv, extra)
    if subprocess:
        exe = pathlib.Path(sys.executable).with_name('headchair_estimate')
        sp.run([str(exe), *argv], check=True, stdout=sp.DEVNULL)
        return None
    from .. import estimate
    with _eye_recorder() as records:
        rc = estimate.main(argv)
    if rc != 0:
        raise RuntimeError(f'headchair_estimate exited {rc}')
    if not records:
        return None
    n = len(read_csv(out_csv).get('frame', []))
    full = [v for v in records if len(v) == n]
    return np.array(full[-1]) if full else None


def score(name: str, truth: Dict[str, np.ndarray], est: Dict[str, np.ndarray],
          eyes: Optional[np.ndarray]) -> CaseScore:
    """Compare one estimate CSV with its truth CSV (row per frame, same order)."""
    n = len(truth['frame'])
    if len(est.get('frame', [])) != n:
        got = len(est.get('frame', []))
        raise RuntimeError(f'{name}: estimator wrote {got} rows for {n} frames')
    yaw, pitch = truth['yaw_deg'], truth['pitch_deg']
    visible = truth['eyes_visible'] == 2
    no_face = truth['eyes_visible'] == 0
    in_range = visible & (np.abs(yaw) <= YAW_RANGE_DEG)
    in_place = visible & (truth.get('shift_mm', np.zeros(n)) <= IN_PLACE_MM)
    errors, covered, covered_in_place, junk, wrong = {}, {}, {}, {}, {}
    for col in ANGLE_COLUMNS:
        v = est[col]
        have = np.isfinite(v)
        err = np.abs(v - yaw)
        errors[col] = err[in_range & have]
        covered[col] = int((visible & have).sum())
        covered_in_place[col] = int((in_place & have).sum())
        junk[col] = int((no_face & have).sum())
        wrong[col] = int((have & (err > WRONG_DEG)).sum())
    a = est['alpha_deg']
    a_have = np.isfinite(a)
    wrong['alpha_deg'] = int((a_have & (np.abs(a - pitch) > WRONG_DEG)).sum())
    junk['alpha_deg'] = int((no_face & a_have).sum())
    scored = a_have & (np.abs(pitch) >= PITCH_SIGN_DEG)
    agree = int((np.sign(a[scored]) == np.sign(pitch[scored])).sum())
    eye_err = np.zeros(0)
    if eyes is not None and len(eyes) == n:
        true = np.stack([truth['right_iris_x'], truth['right_iris_y'],
                         truth['left_iris_x'], truth['left_iris_y']], 1)
        d = np.concatenate([np.hypot(*(eyes[:, 0:2] - true[:, 0:2]).T),
                            np.hypot(*(eyes[:, 2:4] - true[:, 2:4]).T)])
        mask = np.concatenate([visible, visible]) & np.isfinite(d)
        eye_err = d[mask]
    return CaseScore(name, errors, covered, int(visible.sum()), covered_in_place,
                     int(in_place.sum()), junk, int(no_face.sum()), wrong,
                     unasked_motion(truth, est), scale_sums(truth, est), agree, int(scored.sum()),
                     eye_err, n)


def evaluate_case(case: GTCase, workdir: Optional[pathlib.Path] = None,
                  extra: Sequence[str] = (), subprocess: bool = False) -> CaseScore:
    """Render, estimate and score one case (in a temporary folder unless ``workdir``)."""
    with tempfile.TemporaryDirectory(prefix='headchair-gt-') as tmp:
        folder = pathlib.Path(workdir or tmp)
        frames, truth_csv = written_case(case, folder)
        out_csv = folder / 'estimate.csv'
        eyes = run_estimator(case, frames, out_csv, extra, subprocess)
        return score(case.name, read_csv(truth_csv), read_csv(out_csv), eyes)


def pool(name: str, scores: Sequence[CaseScore]) -> CaseScore:
    """Sum the counts and concatenate the errors of several cases."""
    cols = list(scores[0].errors)

    def total(attr: str) -> Dict[str, int]:
        return {c: sum(getattr(s, attr)[c] for s in scores) for c in getattr(scores[0], attr)}
    return CaseScore(name, {c: np.concatenate([s.errors[c] for s in scores]) for c in cols},
                     total('covered'), sum(s.visible for s in scores), total('covered_in_place'),
                     sum(s.visible_in_place for s in scores), total('junk'),
                     sum(s.no_face for s in scores), total('wrong_valid'), total('unasked'),
                     {c: tuple(map(float, np.sum([s.scale_sums[c] for s in scores], axis=0)))
                      for c in scores[0].scale_sums},
                     sum(s.alpha_agree for s in scores), sum(s.alpha_scored for s in scores),
                     np.concatenate([s.eye_errors for s in scores]), sum(s.frames for s in scores))


HEADER = ('| set | β_p MAE | β_p max | β MAE | β max | α sign | β_p est. on | β est. on | '
          'β_p est. on, in place | junk (no face) | valid > 10° | unasked motion | β / α gain | '
          'eye err median / p95 | frames |')


def table_row(s: CaseScore) -> str:
    """One markdown row: the issue's targets in the column order of HEADER."""
    def f(v: float, unit: str = '°') -> str:
        return '–' if not math.isfinite(v) else f'{v:.2f}{unit}'
    return (f'| {s.name} | {f(s.mae("beta_p_deg"))} | {f(s.max("beta_p_deg"))} | '
            f'{f(s.mae("beta_deg"))} | {f(s.max("beta_deg"))} | {f(s.alpha_sign, "")} | '
            f'{f(s.coverage("beta_p_deg"), " %")} | {f(s.coverage("beta_deg"), " %")} | '
            f'{f(s.coverage_in_place("beta_p_deg"), " %")} | '
            f'{s.junk_total} of {s.no_face} | {s.wrong_total} | {s.unasked_total} | '
            f'{f(s.gain("beta_deg"), "")} / {f(s.gain("alpha_deg"), "")} | '
            f'{f(s.eye_px(50), " px")} / {f(s.eye_px(95), " px")} | {s.frames} |')


def table(scores: Sequence[CaseScore]) -> str:
    sep = '|' + '---|' + '---:|' * (HEADER.count('|') - 2)
    return '\n'.join([HEADER, sep] + [table_row(s) for s in scores])


def per_face(cases: Sequence[GTCase], extra: Sequence[str] = (),
             subprocess: bool = False) -> Dict[str, CaseScore]:
    """Scores pooled per face (in case order) plus 'pooled' over all cases."""
    return pooled_by_face(cases, [evaluate_case(c, None, extra, subprocess) for c in cases])


def pooled_by_face(cases: Sequence[GTCase], scores: Sequence[CaseScore]) -> Dict[str, CaseScore]:
    """Already scored ``cases`` pooled per face (in case order) plus 'pooled' over all of them."""
    by_face: Dict[str, List[CaseScore]] = {}
    for case, score in zip(cases, scores):
        by_face.setdefault(case.scene.face, []).append(score)
    out = {name: pool(name, s) for name, s in by_face.items()}
    out['pooled'] = pool('pooled', list(scores))
    return out


# The targets: (label, value of a CaseScore, bound, True if the value must be <= bound);
# the last coverage row puts the bound on the in-place subset (misses there: lost eyes).
TARGETS = {
    'beta_p_mae': ('β_p MAE (deg)', lambda s: s.mae('beta_p_deg'), 0.75, True),
    'beta_p_max': ('β_p max (deg)', lambda s: s.max('beta_p_deg'), 3.0, True),
    'beta_mae': ('fused β MAE (deg)', lambda s: s.mae('beta_deg'), 0.75, True),
    'beta_max': ('fused β max (deg)', lambda s: s.max('beta_deg'), 3.0, True),
    'alpha_sign': ('α sign agreement', lambda s: s.alpha_sign, 0.99, False),
    'beta_p_coverage': ('β_p on face-visible frames (%)', lambda s: s.coverage('beta_p_deg'),
                        98.0, False),
    'beta_coverage': ('β on face-visible frames (%)', lambda s: s.coverage('beta_deg'), 98.0,
                      False),
    'beta_p_coverage_in_place': ('β_p on face-visible frames, head in place (%)',
                                 lambda s: s.coverage_in_place('beta_p_deg'), 98.0, False),
    'no_junk': ('estimates without a face', lambda s: float(s.junk_total), 0.0, True),
    'no_wrong_valid': ('valid frames > 10° off', lambda s: float(s.wrong_total), 0.0, True),
    'no_unasked_motion': ('valid frames that would move the chair unasked',
                          lambda s: float(s.unasked_total), 0.0, True),
}


def meets(key: str, s: CaseScore) -> Tuple[bool, float]:
    """Whether a score meets one target, and the measured value (NaN counts as a miss)."""
    _, value, bound, upper = TARGETS[key]
    v = value(s)
    return (math.isfinite(v) and (v <= bound if upper else v >= bound)), v
