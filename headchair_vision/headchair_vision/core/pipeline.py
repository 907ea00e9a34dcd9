"""One object that turns a camera frame into face features and β_p (paper §2.1-2.1.1).

:class:`FrameProcessor` is shared by vision_node and headchair_estimate so both run the same code
in-process. A second estimator (optical flow, FlowProcessor) plugs in next to it: it takes the same
(frame, stamp, K) and may read the :class:`FrameResult` (face ellipse, eyes) of this one.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Dict, Optional, Tuple

import numpy as np

from .calibration import NEUTRAL_RULES, Calibration, RecentNeutral
from .errors import FrameError
from .eyes import EyePair, cluster_eyes, corner_points, eye_band_mask, match_template
from .haar import HaarFaceLocalizer
from .geometry import HeadGeometry
from .homography import YawEstimator
from .skin import Ellipse, check_bgr, equalized_luminance, plausible_face, skin_face
from .tracking import EyeKalman, EyeStatus

LOCALIZER_NONE, LOCALIZER_SKIN, LOCALIZER_HAAR = 0, 1, 2   # FaceFeatures.LOCALIZER_*


@dataclasses.dataclass
class ProcessorConfig:
    """Tunables of the pipeline (defaults = paper values where the paper gives one)."""

    localizer: str = 'auto'               # 'auto' (skin, Haar if implausible), 'skin', 'haar'
    corner_threshold: float = 100.0       # paper units (see eyes.py)
    kmeans_k: int = 10
    min_correlation: float = 0.55         # template peak below this: no measurement
    acquire_correlation: float = 0.35     # lower bar when first finding eyes (generic template)
    confident_correlation: float = 0.6    # generic-template acquisition above: no eye cascade
    search_radius: float = 0.35           # template search ± this fraction of the eye distance
    kalman_q: float = 1.0
    kalman_r: float = 5.0
    eye_distance_mm: float = 63.0
    pivot_behind_mm: float = 100.0
    auto_calibrate: bool = True           # offline: take the neutral by the ``neutral`` rule
    neutral: str = 'first'                # 'first' (neutral protocol) or 'auto' (steadiest window)
    calibration_frames: int = 15
    calibration_motion_px: float = 0.6
    skin_width: int = 160                 # skin segmented on a frame decimated to ~this width (px)

    def __post_init__(self) -> None:
        if self.localizer not in ('auto', 'skin', 'haar'):
            raise ValueError(f"localizer must be 'auto', 'skin' or 'haar', not {self.localizer!r}")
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
    right_status: EyeStatus = EyeStatus.LOST
    left_status: EyeStatus = EyeStatus.LOST
    calibrated: bool = False
    beta_p: float = float('nan')          # rad, > 0 head turned to the user's left
    beta_variance: float = float('nan')   # rad²
    alpha_p: float = float('nan')         # rad, pitch of the same fit (diagnostic)
    skin_region: Optional[np.ndarray] = None   # largest skin region (uint8), decimated
    skin_downscale: int = 1
    timings: Dict[str, float] = dataclasses.field(default_factory=dict)

    @property
    def eyes_found(self) -> bool:
        return self.right_eye is not None and self.left_eye is not None

    @property
    def valid(self) -> bool:
        return self.face_found and self.eyes_found and bool(np.isfinite(self.beta_p))


class FrameProcessor:
    """Stateful per-camera pipeline: localize, find eyes, track them, estimate β_p."""

    def __init__(self, config: Optional[ProcessorConfig] = None,
                 calibration: Optional[Calibration] = None) -> None:
        self.config = config or ProcessorConfig()
        c = self.config
        self._haar: Optional[HaarFaceLocalizer] = None
        self._trackers = (EyeKalman(c.kalman_q, c.kalman_r), EyeKalman(c.kalman_q, c.kalman_r))
        self._yaw = YawEstimator(c.eye_distance_mm, c.pivot_behind_mm)
        self._collector = NEUTRAL_RULES[c.neutral](c.calibration_frames, c.calibration_motion_px)
        self._recent = RecentNeutral(c.calibration_frames, c.calibration_motion_px)
        self._previous_face: Optional[Ellipse] = None
        self._face_offset: Optional[np.ndarray] = None     # Haar face centre - eye midpoint
        self._skin: Tuple[Optional[np.ndarray], int] = (None, 1)
        self._templates: Optional[Tuple[np.ndarray, np.ndarray]] = None
        self._template_distance = 0.0
        self.calibration: Optional[Calibration] = None
        self._k: Optional[np.ndarray] = None
        self.last_gray: Optional[np.ndarray] = None
        self.last_result: Optional[FrameResult] = None
        if calibration is not None:
            self.apply_calibration(calibration)

    # -- calibration ------------------------------------------------------------------------
    @property
    def geometry(self) -> HeadGeometry:
        """The head geometry β_p is computed with: the calibration's, else the configured one."""
        cal = self.calibration
        if cal is not None and cal.geometry is not None:
            return cal.geometry
        return HeadGeometry(self.config.eye_distance_mm, self.config.pivot_behind_mm)

    def apply_calibration(self, cal: Calibration) -> None:
        """Use ``cal``'s templates, neutral eyes and geometry (intrinsics: each frame's own)."""
        self.calibration = cal
        self._templates = (cal.right_template, cal.left_template)
        self._template_distance = cal.eye_distance_px
        g = self.geometry
        self._yaw = YawEstimator(g.eye_distance_mm, g.pivot_behind_mm)
        self._yaw.calibrate(cal.right_eye, cal.left_eye, cal.camera_matrix)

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
        cal = self._recent.calibration(self._k)
        if cal is None:
            raise FrameError('the eye templates do not fit inside the image')
        geometry = self.calibration.geometry if self.calibration is not None else None
        self.apply_calibration(cal.with_geometry(geometry))
        return self.calibration

    # -- per frame --------------------------------------------------------------------------
    def process(self, bgr: np.ndarray, stamp: float, k: np.ndarray) -> FrameResult:
        """Run the whole pipeline on one BGR uint8 frame taken at ``stamp`` (s), intrinsics K."""
        check_bgr(bgr)
        self._k = np.asarray(k, float)
        t0 = time.perf_counter()
        res = FrameResult(stamp=stamp)
        gray = equalized_luminance(bgr)
        t1 = time.perf_counter()
        res.timings['equalize'] = t1 - t0
        self._skin = (None, 1)
        face, res.localizer = self._localize(bgr, gray)
        res.skin_region, res.skin_downscale = self._skin
        t2 = time.perf_counter()
        res.timings['localize'] = t2 - t1
        self.last_gray, self.last_result = gray, res
        if face is None:
            self._lose_face()
            res.timings['total'] = t2 - t0
            return res
        pair = self._measure_eyes(gray, face, res)
        if pair is None and res.localizer == LOCALIZER_SKIN and not self._tracking() \
                and not self._haar_confirms(gray, face):
            self._lose_face()                 # skin-coloured object without eyes or face pattern
            res.localizer = LOCALIZER_NONE
            res.corners, res.clusters = res.corners[:0], res.clusters[:0]
            res.timings['total'] = time.perf_counter() - t0
            return res
        if pair is None and res.localizer == LOCALIZER_HAAR and self._face_offset is not None:
            face, res.localizer = self._haar_face(gray)       # eyes gone: is the face still there?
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

    def _lose_face(self) -> None:
        for t in self._trackers:
            t.reset()
        self._previous_face = None
        self._face_offset = None
        self._collector.clear()
        self._recent.clear()
        if self.calibration is None:
            self._templates = None          # next face: generic template again

    def _localize(self, bgr: np.ndarray, gray: np.ndarray) -> Tuple[Optional[Ellipse], int]:
        c = self.config
        h, w = gray.shape
        if c.localizer != 'haar':
            down = max(1, int(w // max(c.skin_width, 16)))
            face, region = skin_face(bgr, down)
            self._skin = (region, down)
            if plausible_face(face, w, h, self._previous_face):
                self._previous_face = face
                return face, LOCALIZER_SKIN
            if c.localizer == 'skin':
                return None, LOCALIZER_NONE
        tracked = self._face_from_eyes()
        if tracked is not None:
            return tracked, LOCALIZER_HAAR
        return self._haar_face(gray)

    def _tracking(self) -> bool:
        return all(t.initialized for t in self._trackers)

    def _haar_confirms(self, gray: np.ndarray, face: Ellipse) -> bool:
        if self._haar is None:
            self._haar = HaarFaceLocalizer()
        return self._haar.confirm(gray, face)

    def _haar_face(self, gray: np.ndarray) -> Tuple[Optional[Ellipse], int]:
        if self._haar is None:
            self._haar = HaarFaceLocalizer()
        face = self._haar.locate(gray)
        self._previous_face = face
        self._face_offset = None
        return (face, LOCALIZER_HAAR) if face is not None else (None, LOCALIZER_NONE)

    def _face_from_eyes(self) -> Optional[Ellipse]:
        """While both eyes are tracked, carry the last Haar ellipse along with them (no cascade)."""
        pr, pl = (t.predict_position() for t in self._trackers)
        if self._previous_face is None or self._face_offset is None or pr is None or pl is None:
            return None
        cx, cy = 0.5 * (pr + pl) + self._face_offset
        return dataclasses.replace(self._previous_face, cx=float(cx), cy=float(cy))

    def _template_for(self, distance: float) -> Tuple[np.ndarray, np.ndarray]:
        if self._templates is None:
            from .calibration import default_templates
            self._templates, self._template_distance = default_templates()
        if abs(distance / self._template_distance - 1.0) < 0.12:
            return self._templates
        from .calibration import rescale
        return rescale(self._templates, distance / self._template_distance)

    def _measure_eyes(self, gray: np.ndarray, face: Ellipse, res: FrameResult) -> Optional[EyePair]:
        """Step 5: corners + K-means (candidate pairs), normalized correlation near prediction."""
        c = self.config
        x0, y0, x1, y1 = face.bbox(gray.shape[1], gray.shape[0])
        roi = gray[y0:y1, x0:x1]
        band = eye_band_mask(gray.shape, face)[y0:y1, x0:x1]
        t0 = time.perf_counter()
        pts = (corner_points(roi, band, c.corner_threshold) if roi.size
               else np.zeros((0, 2), np.float32))
        res.corners = pts + np.array([x0, y0], np.float32)
        t1 = time.perf_counter()
        res.timings['corners'] = t1 - t0
        # The generic default template gets a lower bar; the user's own template does not.
        bar = c.min_correlation if self.calibration is not None else c.acquire_correlation
        predicted = [t.predict_position() for t in self._trackers]
        if predicted[0] is not None and predicted[1] is not None:
            pair = self._correlate(gray, EyePair(predicted[0], predicted[1]), (1.0, 0.5), bar)
            res.timings['correlation'] = time.perf_counter() - t1
            return pair if pair is not None and self._plausible(pair, face) else None
        # Acquisition: every geometric candidate pair is refined; the best-correlating one wins.
        candidates, res.clusters = cluster_eyes(res.corners, face, c.kmeans_k)
        t2 = time.perf_counter()
        res.timings['kmeans'] = t2 - t1
        scored = []
        for cand in candidates[:8]:
            pair = self._correlate(gray, cand, (0.6, 0.6), bar)
            if pair is not None:             # again, with the template scaled to the refined pair
                again = self._correlate(gray, pair, (0.3, 0.3), bar)
                pair = again if again is not None and again.score >= pair.score else pair
            if pair is not None and self._plausible(pair, face, acquiring=True):
                scored.append(pair)
        best = max(scored, key=lambda p: p.score) if scored else None
        if self.calibration is None and (best is None or best.score < c.confident_correlation):
            # The generic template is unsure (glasses, another face): trust the eye cascade,
            # refined by the template only where that agrees closely.
            haar = self._haar_eyes(gray, face)
            if haar is not None:
                refined = self._correlate(gray, haar, (0.25, 0.25), c.min_correlation)
                best = refined if refined is not None else haar
        res.timings['correlation'] = time.perf_counter() - t2
        if (best is not None and self.calibration is None
                and not best.score >= c.confident_correlation):
            self._provisional_templates(gray, best)      # the generic template fits this face badly
        return best

    def _haar_eyes(self, gray: np.ndarray, face: Ellipse) -> Optional[EyePair]:
        """Acquisition fallback: the eye cascade (handles glasses) when no template matched."""
        if self._haar is None:
            self._haar = HaarFaceLocalizer()
        found = self._haar.eyes(gray, face)
        if found is None:
            return None
        pair = EyePair(found[0], found[1])
        return pair if self._plausible(pair, face, acquiring=True) else None

    def _provisional_templates(self, gray: np.ndarray, pair: EyePair) -> None:
        """Before calibration, track with templates cut from this very frame (any face works)."""
        cal = Calibration.capture(gray, pair.right, pair.left, np.eye(3))
        if cal is not None:
            self._templates = (cal.right_template, cal.left_template)
            self._template_distance = cal.eye_distance_px

    def _correlate(self, gray: np.ndarray, around: EyePair, reach: Tuple[float, float],
                   threshold: float) -> Optional[EyePair]:
        """Template search for both eyes within ±reach·search_radius·distance of ``around``."""
        dist = around.distance
        templates = self._template_for(dist)
        r = self.config.search_radius * dist
        radius = (max(2, int(round(reach[0] * r))), max(2, int(round(reach[1] * r))))
        found, scores = [], []
        for centre, tmpl in zip((around.right, around.left), templates):
            pos, score = match_template(gray, tmpl, centre, radius)
            if pos is None or score < threshold:
                return None
            found.append(pos)
            scores.append(score)
        return EyePair(found[0], found[1], float(min(scores)))

    @staticmethod
    def _plausible(pair: EyePair, face: Ellipse, acquiring: bool = False) -> bool:
        """Eye pair vs face width: 0.22-0.8 of it when first found (0.15 while tracking), ~level."""
        dx, dy = pair.left - pair.right
        low = 0.22 if acquiring else 0.15
        return (low * face.l2 <= dx <= 0.8 * face.l2 + 4
                and abs(dy) <= (0.25 if acquiring else 0.35) * dx)

    def _track(self, pair: Optional[EyePair], shape: Tuple[int, int], res: FrameResult) -> None:
        """Step 3: one Kalman filter per eye; prediction when the measurement is missing/gated."""
        bounds = (float(shape[1]), float(shape[0]))
        zs = (pair.right, pair.left) if pair is not None else (None, None)
        out = [t.step(z, bounds) for t, z in zip(self._trackers, zs)]
        (res.right_eye, res.right_status), (res.left_eye, res.left_status) = out
        if res.right_eye is None or res.left_eye is None:
            for t in self._trackers:
                t.reset()
            res.right_eye = res.left_eye = None
            res.right_status = res.left_status = EyeStatus.LOST

    def _estimate(self, gray: np.ndarray, res: FrameResult) -> None:
        if not res.eyes_found:
            self._collector.clear()
            self._recent.clear()
            return
        measured = res.right_status == EyeStatus.MEASURED and res.left_status == EyeStatus.MEASURED
        self._recent.add(gray, res.right_eye, res.left_eye, measured, res.stamp)
        if self.calibration is None and self.config.auto_calibrate and self._k is not None:
            if self._collector.add(gray, res.right_eye, res.left_eye, measured, res.stamp):
                cal = self._collector.calibration(self._k)
                if cal is not None:
                    self.apply_calibration(cal)
        res.calibrated = self.calibration is not None
        if not res.calibrated:
            return
        yaw = self._yaw.estimate(res.right_eye, res.left_eye)
        predicted = EyeStatus.PREDICTED in (res.right_status, res.left_status)
        res.beta_p, res.alpha_p = yaw.beta, yaw.alpha
        res.beta_variance = yaw.variance * (4.0 if predicted else 1.0)
