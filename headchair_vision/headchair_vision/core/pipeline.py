"""One object that turns a camera frame into face features and β_p (paper §2.1-2.1.1).

:class:`FrameProcessor` is shared by vision_node and headchair_estimate so both run the same code
in-process. A second estimator (optical flow, FlowProcessor) plugs in next to it: it takes the same
(frame, stamp, K) and may read the :class:`FrameResult` (face ellipse, eyes) of this one.
"""
from __future__ import annotations

import collections
import dataclasses
import functools
import math
import time
from typing import Deque, Dict, Optional, Tuple

import numpy as np

from .body_shift import BodyShift
from .calibration import NEUTRAL_RULES, Calibration, RecentNeutral
from .errors import FrameError
from .eye_measure import LOCALIZER_HAAR, LOCALIZER_NONE, LOCALIZER_SKIN, EyeMeasurement
from .eyes import EyePair, FaceShapeEvidence, straddles_face_axis
from .face_localization import FaceLocalization
from .geometry import MEASURED_SOURCES, HeadGeometry
from .haar import HaarFaceLocalizer
from .homography import YawEstimator
from .iris import iris_pair, neutral_irises
from .landmarks import FaceLandmarks, LandmarkLocalizer
from .plausibility import Estimate, Plausibility, PlausibilityConfig
from .skin import Ellipse, check_bgr, equalized_luminance
from .tracking import EyeKalman, EyeStatus

EYE_POINTS = ('template', 'iris')


@dataclasses.dataclass
class ProcessorConfig:
    """Tunables of the pipeline (defaults = paper values where the paper gives one)."""

    localizer: str = 'auto'               # 'auto' (skin, Haar if implausible), 'skin', 'haar'
    eye_localizer: str = 'template'       # 'template' (paper NCC) or 'landmarks' (68-point fit)
    landmark_model: str = ''              # shape predictor .dat; '' = Debian's libdlib-data file
    confirm_frames: int = 2               # plausible frames in a row before β_p is reported
    max_valid_predicted: int = 0          # β_p from predicted eyes for at most this many frames
    corner_threshold: float = 100.0       # paper units (see eyes.py)
    kmeans_k: int = 10
    min_correlation: float = 0.55         # template peak below this: no measurement
    shape_agreement: float = 0.1          # eye distances: the other shape's match, as close
    shape_agreement_floor: float = 0.45   # ... lets the face's shape measure from this peak
    acquire_correlation: float = 0.3      # lower bar when first finding eyes (generic template)
    confident_correlation: float = 0.6    # generic-template acquisition above: no own templates
    search_radius: float = 0.35           # template search ± this fraction of the eye distance
    eye_shape: str = 'auto'               # template foreshortening: 'flat', 'curved', 'auto'
    eye_surface_angle_deg: float = 45.0   # the curved face's skin angle at the eyes (eyes.py)
    eye_position: str = 'measured'        # β_p from the matched eye, or 'filtered' (Kalman)
    eye_point: str = 'template'           # β_p from the match's centre or the 'iris' inside it
    kalman_q: float = 1.0
    kalman_r: float = 5.0
    eye_distance_mm: float = 63.0
    pivot_behind_mm: float = 100.0
    auto_calibrate: bool = True           # offline: take the neutral by the ``neutral`` rule
    neutral: str = 'first'                # 'first' (neutral protocol) or 'auto' (steadiest window)
    calibration_frames: int = 15
    calibration_motion_px: float = 0.6
    skin_width: int = 160                 # skin segmented on a frame decimated to ~this width (px)
    plausibility: PlausibilityConfig = dataclasses.field(default_factory=PlausibilityConfig)

    def __post_init__(self) -> None:
        if self.localizer not in ('auto', 'skin', 'haar'):
            raise ValueError(f"localizer must be 'auto', 'skin' or 'haar', not {self.localizer!r}")
        if self.eye_localizer not in ('landmarks', 'template'):
            raise ValueError("eye_localizer must be 'landmarks' or 'template', "
                             f'not {self.eye_localizer!r}')
        if self.eye_position not in ('measured', 'filtered'):
            raise ValueError("eye_position must be 'measured' or 'filtered', "
                             f'not {self.eye_position!r}')
        if self.eye_point not in EYE_POINTS:
            raise ValueError(f'eye_point must be one of {EYE_POINTS}, not {self.eye_point!r}')
        if self.eye_shape not in FaceShapeEvidence.MODES:
            raise ValueError(f'eye_shape must be one of {FaceShapeEvidence.MODES}, '
                             f'not {self.eye_shape!r}')
        if self.neutral not in NEUTRAL_RULES:
            raise ValueError(f'neutral must be one of {sorted(NEUTRAL_RULES)}, '
                             f'not {self.neutral!r}')


@dataclasses.dataclass
class FrameResult:
    """Everything one frame produced; NaN / None where a stage had nothing."""

    stamp: float
    face_found: bool = False
    localizer: int = LOCALIZER_NONE
    ellipse: Optional[Ellipse] = None
    corners: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2), np.float32))
    clusters: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2), np.float32))
    right_eye: Optional[np.ndarray] = None
    left_eye: Optional[np.ndarray] = None
    irises: Optional[Tuple[np.ndarray, np.ndarray]] = None   # measured eyes' irises (eye_point)
    yaw_points: Optional[Tuple[np.ndarray, np.ndarray]] = None  # what β_p was fitted to
    right_status: EyeStatus = EyeStatus.LOST
    left_status: EyeStatus = EyeStatus.LOST
    calibrated: bool = False
    beta_p: float = float('nan')          # rad, > 0 head turned to the user's left
    beta_variance: float = float('nan')   # rad²
    alpha_p: float = float('nan')         # rad, pitch of the same fit (diagnostic)
    fit_residual_px: float = float('nan')  # RMS misfit of the eye model
    implausible: Tuple[str, ...] = ()     # failed plausibility checks (β_p then invalid)
    pending: Optional[Tuple[float, float]] = None  # (β_p, α_p) of a plausible, unconfirmed frame
    landmarks: Optional[np.ndarray] = None     # (68, 2) px when the landmark localizer ran
    skin_region: Optional[np.ndarray] = None   # largest skin region (uint8), decimated
    skin_downscale: int = 1
    timings: Dict[str, float] = dataclasses.field(default_factory=dict)

    @property
    def eyes_found(self) -> bool:
        return self.right_eye is not None and self.left_eye is not None

    @property
    def valid(self) -> bool:
        return self.face_found and self.eyes_found and bool(np.isfinite(self.beta_p))


class FrameProcessor(EyeMeasurement, FaceLocalization):
    """Stateful per-camera pipeline: localize, find eyes, track them, estimate β_p."""

    def __init__(self, config: Optional[ProcessorConfig] = None,
                 calibration: Optional[Calibration] = None) -> None:
        self.config = config or ProcessorConfig()
        c = self.config
        self._trackers = (EyeKalman(c.kalman_q, c.kalman_r), EyeKalman(c.kalman_q, c.kalman_r))
        self._yaw = YawEstimator(c.eye_distance_mm, c.pivot_behind_mm)
        self._collector = NEUTRAL_RULES[c.neutral](c.calibration_frames, c.calibration_motion_px)
        self._recent = RecentNeutral(c.calibration_frames, c.calibration_motion_px)
        # (stamp, face width px) of the neutral-like frames a calibration may average
        self._face_widths: Deque[Tuple[float, float]] = collections.deque(
            maxlen=2 * c.calibration_frames)
        self.off_axis_pairs = 0      # measured pairs refused as a neutral: not either side
        self._previous_face: Optional[Ellipse] = None
        self._inside_check: Optional[Tuple[Ellipse, Optional[Ellipse]]] = None  # face_localization
        self._face_offset: Optional[np.ndarray] = None     # Haar face centre - eye midpoint
        self._skin: Tuple[Optional[np.ndarray], int] = (None, 1)
        self._templates: Optional[Tuple[np.ndarray, np.ndarray]] = None
        self._template_distance = 0.0
        self._seed_templates: Optional[Tuple[Tuple[np.ndarray, np.ndarray], float]] = None
        self.calibration: Optional[Calibration] = None
        self._k: Optional[np.ndarray] = None
        self._landmark_fit: Optional[LandmarkLocalizer] = None
        self._landmarks: Optional[FaceLandmarks] = None     # last frame's fit while tracking
        self._landmark_source = LOCALIZER_NONE
        self._since_measured = 0
        self._plausible_run = 0               # consecutive plausible estimates of this track
        self._last_good: Optional[EyePair] = None
        self._iris_offset = (np.zeros(2), np.zeros(2))  # iris - tracked eye, last measured
        self._face_shape = FaceShapeEvidence(c.eye_shape)
        self.plausibility = Plausibility(c.plausibility)
        self._body = BodyShift()              # the body below the face: a slide's witness
        if c.eye_localizer == 'landmarks':
            self._landmark_fit = LandmarkLocalizer(c.landmark_model or None)
        self._bgr = np.zeros((1, 1, 3), np.uint8)       # the frame being processed
        self.last_gray: Optional[np.ndarray] = None
        self.last_result: Optional[FrameResult] = None
        if calibration is not None:
            self.apply_calibration(calibration)

    @functools.cached_property
    def _haar(self) -> HaarFaceLocalizer:
        """The Haar cascades, loaded at first use: the skin path and templates never need them."""
        return HaarFaceLocalizer()

    # -- calibration ------------------------------------------------------------------------
    @property
    def geometry(self) -> HeadGeometry:
        """The head geometry β_p is computed with: the calibration's, else the configured one."""
        cal = self.calibration
        if cal is not None and cal.geometry is not None:
            return cal.geometry
        return HeadGeometry(self.config.eye_distance_mm, self.config.pivot_behind_mm)

    @property
    def face_shape(self) -> str:
        """'curved' or 'flat': how the eye templates are foreshortened now (eye_shape)."""
        return 'curved' if self._face_shape.curved else 'flat'

    def seed_templates(self, templates: Tuple[np.ndarray, np.ndarray], distance: float) -> None:
        """Acquire with these templates, not the generic one (offline: the user's own, later)."""
        self._seed_templates = (templates, float(distance))
        self._templates = None

    def apply_calibration(self, cal: Calibration) -> None:
        """Use ``cal``'s templates, neutral eyes and geometry (intrinsics: each frame's own)."""
        if self.calibration is None or cal.right_template is not self.calibration.right_template:
            self._face_shape.reset()          # new templates: the shape evidence was the old ones'
        self.calibration = cal
        self.plausibility.new_neutral()       # learn the outline again, from this neutral's turns
        self._body.forget()
        self._templates = (cal.right_template, cal.left_template)
        self._template_distance = cal.eye_distance_px
        g = self.geometry
        self._yaw = YawEstimator(g.eye_distance_mm, g.pivot_behind_mm)
        neutral = self.neutral_points
        self._iris_offset = (neutral[0] - cal.right_eye, neutral[1] - cal.left_eye)
        self._yaw.calibrate(*neutral, cal.camera_matrix)

    @property
    def neutral_points(self) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """The neutral eyes as the points β_p uses (eye_point): the irises sit in the templates."""
        cal = self.calibration
        if cal is None or self.config.eye_point != 'iris':
            return None if cal is None else (cal.right_eye, cal.left_eye)
        return neutral_irises(cal.right_eye, cal.left_eye,
                              (cal.right_template, cal.left_template), cal.eye_distance_px)

    def _yaw_points(self, res: 'FrameResult') -> Tuple[np.ndarray, np.ndarray]:
        """The eye points of this frame β_p is fitted to.

        With ``eye_point: iris`` a predicted eye (no match to refine) keeps the last measured
        frame's iris offset, so a bridged frame does not jump between the two definitions.
        """
        if self.config.eye_point != 'iris':
            return res.right_eye, res.left_eye
        if res.irises is not None:
            self._iris_offset = (res.irises[0] - res.right_eye, res.irises[1] - res.left_eye)
            return res.irises
        return res.right_eye + self._iris_offset[0], res.left_eye + self._iris_offset[1]

    def set_geometry(self, geometry: HeadGeometry) -> Calibration:
        """Keep the neutral, estimate with ``geometry`` from now on (after a calibration turn)."""
        if self.calibration is None:
            raise FrameError('no neutral yet: calibrate first')
        self.apply_calibration(self.calibration.with_geometry(geometry))
        return self.calibration

    def fallback_calibration(self) -> Optional[Calibration]:
        """The stillest window seen while auto-calibrating, even if not steady (offline use)."""
        return None if self._k is None else self._collector.best_calibration(self._k)

    def calibrate_now(self) -> Calibration:
        """Neutral = the latest frames while the eyes stayed put; FrameError if it cannot be.

        The current frame must have a face and both eyes measured; earlier frames join while
        their eyes are within the neutral tolerance of the current ones (RecentNeutral).
        """
        r = self.last_result
        if r is None or self.last_gray is None or self._k is None:
            raise FrameError('no frame processed yet')
        if not r.face_found:
            raise FrameError('no face in the current frame')
        if r.right_status != EyeStatus.MEASURED or r.left_status != EyeStatus.MEASURED:
            raise FrameError('both eyes must be measured in the current frame')
        if not straddles_face_axis(r.right_eye, r.left_eye, r.ellipse):
            raise FrameError("the eyes found are not either side of the face's centre line "
                             '(a glasses rim, a brow end or the nose bridge?): look straight '
                             'ahead and calibrate again')
        cal = self._recent.calibration(self._k)
        if cal is None:
            raise FrameError('the eye templates do not fit inside the image')
        geometry = self.calibration.geometry if self.calibration is not None else None
        if geometry is not None and geometry.source in MEASURED_SOURCES:
            self.apply_calibration(cal.with_geometry(geometry))
        else:       # assumed or face width (a loaded file's too): the new pair is judged afresh
            self.apply_calibration(self._sized(cal, self.last_gray))
        return self.calibration

    # -- per frame --------------------------------------------------------------------------
    def process(self, bgr: np.ndarray, stamp: float, k: np.ndarray) -> FrameResult:
        """Run the whole pipeline on one BGR uint8 frame taken at ``stamp`` (s), intrinsics K."""
        check_bgr(bgr)
        self._k = np.asarray(k, float)
        self._bgr = bgr                      # the frame as shot, for the eye cascades
        t0 = time.perf_counter()
        res = FrameResult(stamp=stamp)
        gray = equalized_luminance(bgr)
        t1 = time.perf_counter()
        res.timings['equalize'] = t1 - t0
        self._skin = (None, 1)
        landmark_track = self._landmarks is not None
        if landmark_track:                   # tracking: the last fit is the face box
            face, res.localizer = self._landmarks.ellipse(), self._landmark_source
        else:
            face, res.localizer = self._localize(bgr, gray)
        t2 = time.perf_counter()
        res.timings['localize'] = t2 - t1
        self.last_gray, self.last_result = gray, res
        pair = self._measure_eyes(gray, face, res) if face is not None else None
        if landmark_track and pair is None:  # the track failed: is there a face at all?
            face, res.localizer = self._localize(bgr, gray)
            pair = self._measure_eyes(gray, face, res) if face is not None else None
        res.skin_region, res.skin_downscale = self._skin
        if face is None:
            self._lose_face()
            res.timings['total'] = time.perf_counter() - t0
            return res
        if pair is None and res.localizer == LOCALIZER_SKIN and not self._tracking() \
                and not self._haar_confirms(gray, face):
            self._lose_face()                 # skin-coloured object without eyes or face pattern
            res.localizer = LOCALIZER_NONE
            res.corners, res.clusters = res.corners[:0], res.clusters[:0]
            res.timings['total'] = time.perf_counter() - t0
            return res
        if pair is None and res.localizer == LOCALIZER_HAAR and self._face_offset is not None:
            face, res.localizer = self._haar_face(gray, bgr)  # eyes gone: is the face still there?
            if face is None:
                self._lose_face()
                res.timings['total'] = time.perf_counter() - t0
                return res
            pair = self._measure_eyes(gray, face, res)
        res.face_found, res.ellipse = True, face
        t3 = time.perf_counter()
        self._track(pair, gray.shape, res)
        if res.localizer == LOCALIZER_HAAR and res.eyes_found and self._face_offset is None:
            self._face_offset = np.array([face.cx, face.cy]) - 0.5 * (res.right_eye + res.left_eye)
        self._estimate(gray, res)
        t4 = time.perf_counter()
        res.timings['track_estimate'] = t4 - t3
        res.timings['total'] = t4 - t0
        return res

    def reacquire(self) -> None:
        """Drop the eye track (an implausible estimate): the next frame finds the eyes afresh.

        The turn-rate reference is kept: the head has not moved far in ``rate_window_s``, so a
        re-acquired pair far from the last valid pose is rejected too. The next pair is a fresh
        track whatever dropped this one (a flow disagreement left the count of plausible frames
        standing: a lit pair re-found under the eyes was reported at once, α 16° for 4°).
        """
        self._plausible_run = 0
        for t in self._trackers:
            t.reset()
        self._landmarks = None
        self._face_offset = None
        self._yaw.restart()

    def check_flow(self, res: FrameResult, beta_f: float, beta_f_valid: bool,
                   alpha_f: float = math.nan, alpha_f_valid: bool = False) -> Tuple[str, ...]:
        """Cross-check a valid β_p with the same frame's β_f, and α_p with α_f.

        On disagreement the frame is invalidated and the eyes re-acquired. Returns the axes that
        disagree ('beta', 'alpha'; empty when the frame stands): on 'beta' the caller restarts
        the flow too; on 'alpha' alone it keeps the flow, whose pitch is the one witness of a
        nod the re-acquired eyes may not follow, but publishes nothing from it this frame.
        """
        if not res.valid:
            return ()
        axes = self.plausibility.flow_disagreement(
            res.beta_p, beta_f if beta_f_valid else math.nan,
            res.alpha_p, alpha_f if alpha_f_valid else math.nan)
        if axes:
            self._invalidate(res, ('flow_disagreement',))
            self.reacquire()
        return axes

    @staticmethod
    def _invalidate(res: FrameResult, reasons: Tuple[str, ...]) -> None:
        res.implausible = res.implausible + reasons
        res.beta_p = res.alpha_p = res.beta_variance = float('nan')

    def _lose_face(self) -> None:
        self._landmarks = None
        self._last_good = None
        self._yaw.restart()
        self._plausible_run = 0             # a face that comes back proves itself again
        for t in self._trackers:
            t.reset()
        self._previous_face = None
        self._face_offset = None
        self._collector.clear()
        self._recent.clear()
        if self.calibration is None:
            self._templates = None          # next face: generic template again

    def _track(self, pair: Optional[EyePair], shape: Tuple[int, int], res: FrameResult) -> None:
        """Step 3: one Kalman filter per eye; prediction when the measurement is missing/gated."""
        bounds = (float(shape[1]), float(shape[0]))
        zs = (pair.right, pair.left) if pair is not None else (None, None)
        out = [t.step(z, bounds) for t, z in zip(self._trackers, zs)]
        if self.config.eye_position == 'measured':
            # The filter gates, centres the search and bridges a miss; its constant-velocity
            # state overshoots a head that stops turning (3-7 px at 10 fps, measured), so a
            # measured eye is reported where it was matched.
            out = [(np.array(z, float), st) if st == EyeStatus.MEASURED else (pos, st)
                   for (pos, st), z in zip(out, zs)]
        (res.right_eye, res.right_status), (res.left_eye, res.left_status) = out
        if res.right_eye is None or res.left_eye is None:
            for t in self._trackers:
                t.reset()
            res.right_eye = res.left_eye = None
            res.right_status = res.left_status = EyeStatus.LOST

    def _estimate(self, gray: np.ndarray, res: FrameResult) -> None:
        if not res.eyes_found:
            self._collector.clear()
            self._plausible_run = 0
            self._recent.clear()
            return
        measured = res.right_status == EyeStatus.MEASURED and res.left_status == EyeStatus.MEASURED
        if measured and self.config.eye_point == 'iris':
            res.irises = iris_pair(gray, res.right_eye, res.left_eye)
        neutral_like = measured and straddles_face_axis(res.right_eye, res.left_eye, res.ellipse)
        self.off_axis_pairs += int(measured and not neutral_like)
        self._recent.add(gray, res.right_eye, res.left_eye, neutral_like, res.stamp)
        if neutral_like:
            self._face_widths.append((res.stamp, float(res.ellipse.l2)))
        if self.calibration is None and self.config.auto_calibrate and self._k is not None:
            if self._collector.add(gray, res.right_eye, res.left_eye, neutral_like, res.stamp):
                cal = self._collector.calibration(self._k)
                if cal is not None:
                    self.apply_calibration(self._sized(cal, gray))
        res.calibrated = self.calibration is not None
        predicted = EyeStatus.PREDICTED in (res.right_status, res.left_status)
        self._since_measured = self._since_measured + 1 if predicted else 0
        if not res.calibrated or self._since_measured > self.config.max_valid_predicted:
            self._plausible_run = 0
            return
        res.yaw_points = self._yaw_points(res)
        yaw = self._yaw.estimate(*res.yaw_points)
        res.beta_p, res.alpha_p = yaw.beta, yaw.alpha
        res.beta_variance = yaw.variance * (4.0 if predicted else 1.0)
        res.fit_residual_px = yaw.residual_px
        failed = self.plausibility.verdict(
            Estimate(res.stamp, res.right_eye, res.left_eye, yaw.beta, yaw.alpha, yaw.residual_px,
                     res.ellipse, res.ellipse.cx if res.localizer == LOCALIZER_SKIN else math.nan,
                     self._body.measure(gray, res.ellipse, yaw.beta)),
            self.calibration.eye_distance_px)
        if failed:
            self._invalidate(res, failed)
            self.reacquire()
            return
        if not predicted:
            self._last_good = EyePair(res.right_eye.copy(), res.left_eye.copy())
        self._plausible_run += 1
        if self._plausible_run < self.config.confirm_frames:   # a fresh track proves itself first
            res.pending = (res.beta_p, res.alpha_p)
            res.beta_p = res.alpha_p = res.beta_variance = float('nan')
