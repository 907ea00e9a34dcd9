"""Step 5 of the per-frame pipeline: the eye pair of a face (paper §2.1 step 5, or landmarks).

:class:`EyeMeasurement` is FrameProcessor's base: the per-frame state (trackers, templates,
calibration, the landmark track) lives in FrameProcessor; these methods only measure. Two
localizers answer the same question: 'template' (the paper: min-eigenvalue corners, K-means
candidate pairs, normalized correlation with the eye templates near the Kalman prediction) and
'landmarks' (the eye centres of a 68-point fit, checked against the same templates).
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, List, Optional, Tuple

import cv2
import numpy as np

from .brows import eyes_below_brows
from .calibration import Calibration, default_templates, rescale
from .eyes import (FEW_CORNERS, EyePair, band_corners, cluster_eyes, eye_foreshortening,
                   foreshortened, match_template, plausible_pair)
from .landmarks import box_from_ellipse
from .skin import Ellipse

if TYPE_CHECKING:
    from .pipeline import FrameResult

LOCALIZER_NONE, LOCALIZER_SKIN, LOCALIZER_HAAR = 0, 1, 2   # FaceFeatures.LOCALIZER_*
# Eye distances the two eyes' moves may differ by when each takes its own best match: a head
# moves both alike between frames; one eye jumping onto a board's edge moved 0.17 (measured:
# 0.06 lost astro_c's 20° holds again, 0.1 let its eyes slide 2-3 px at IPD 58 mm).
EACH_EYE_RIGID = 0.08


def _apart(a: EyePair, b: EyePair) -> float:
    """The farther of the two eyes' distances between pairs ``a`` and ``b`` (px)."""
    return float(max(np.hypot(*(a.right - b.right)), np.hypot(*(a.left - b.left))))


class EyeMeasurement:
    """Eye measurement methods of FrameProcessor (its attributes are documented there)."""

    def _template_for(self, distance: float) -> Tuple[np.ndarray, np.ndarray]:
        if self._templates is None:
            self._templates, self._template_distance = (self._seed_templates
                                                        or default_templates())
        if abs(distance / self._template_distance - 1.0) < 0.12:
            return self._templates
        return rescale(self._templates, distance / self._template_distance)

    def _measure_eyes(self, gray: np.ndarray, face: Ellipse,
                      res: 'FrameResult') -> Optional[EyePair]:
        """Step 5: corners + K-means (candidate pairs), normalized correlation near prediction."""
        c = self.config
        t0 = time.perf_counter()
        res.corners = band_corners(gray, face, c.corner_threshold)
        t1 = time.perf_counter()
        res.timings['corners'] = t1 - t0
        if self._landmark_fit is not None:
            t2 = time.perf_counter()
            pair = self._landmark_eyes(gray, face, res)
            res.timings['landmarks'] = time.perf_counter() - t2
            return pair
        # The generic default template gets a lower bar; the user's own template does not.
        own = self.calibration is not None or self._seed_templates is not None
        bar = c.min_correlation if own else c.acquire_correlation
        predicted = [t.predict_position() for t in self._trackers]
        if predicted[0] is not None and predicted[1] is not None:
            pair = self._correlate(gray, EyePair(predicted[0], predicted[1]), (1.0, 0.5), bar)
            res.timings['correlation'] = time.perf_counter() - t1
            return pair if pair is not None and plausible_pair(pair, face) else None
        # Acquisition: every geometric candidate pair is refined; the best-correlating one wins.
        candidates, res.clusters = cluster_eyes(res.corners, face, c.kmeans_k)
        if not candidates and len(res.corners) < FEW_CORNERS:    # a dark face: eyes.py
            stretched = band_corners(gray, face, c.corner_threshold, stretched=True)
            candidates, res.clusters = cluster_eyes(stretched, face, c.kmeans_k)
        t2 = time.perf_counter()
        res.timings['kmeans'] = t2 - t1
        scored = []
        for cand in self._anchors() + candidates[:8]:
            pair = self._correlate(gray, cand, (0.6, 0.6), bar)
            if pair is not None:             # again, with the template scaled to the refined pair
                again = self._correlate(gray, pair, (0.3, 0.3), bar)
                pair = again if again is not None and again.score >= pair.score else pair
            if pair is not None and plausible_pair(pair, face, acquiring=True):
                scored.append(pair)
        best = max(scored, key=lambda p: p.score) if scored else None
        if best is not None:
            shot = cv2.cvtColor(self._bgr, cv2.COLOR_BGR2GRAY)   # the frame as shot, once
            if self.calibration is None:
                # Ask the eye cascades, even when the template is confident (messi at IPD
                # 68 mm: its inner corners at 0.615). Where the template's pair is another
                # feature (brows, rims, corners: over a quarter of the eye distance away), trust
                # the cascades, refined by the template only where that agrees closely. Alone,
                # where the template found no pair, the cascades' pair is not taken
                # (docs/vision-eyes.md: it made neutrals of moving heads), so they are not run
                # then (about 130 ms a call).
                haar = self._haar_eyes(face, shot)
                if haar is not None and _apart(best, haar) > 0.25 * haar.distance:
                    refined = self._correlate(gray, haar, (0.25, 0.25), c.min_correlation)
                    best = refined if refined is not None else haar
            # Brows taken for eyes (brows.py): the eyes under them. Also once calibrated: the
            # user's own neutral templates found astro_b's heavy brows when its track was
            # re-acquired on a 15 deg nod, and the pair read alpha ~ 0 (docs/accuracy.md).
            under = eyes_below_brows(shot, best)
            if under is not None and plausible_pair(under, face, acquiring=True):
                best = under
        res.timings['correlation'] = time.perf_counter() - t2
        if best is not None and self.calibration is None \
                and not best.score >= c.confident_correlation:
            self._provisional_templates(gray, best)      # the generic template fits this face badly
        return best

    def _landmark_eyes(self, gray: np.ndarray, face: Ellipse,
                       res: 'FrameResult') -> Optional[EyePair]:
        """Eye centres of the 68-point fit; checked against the user's eye templates.

        Acquiring (no track): the fit starts from the face ellipse, and a skin region must also
        be a face for the Haar cascade. Tracking: the fit starts from the last frame's box and
        both eye patches must still correlate with the templates (eyes shut, occluded, face
        gone: no measurement, and the track is dropped).
        """
        c = self.config
        previous, self._landmarks = self._landmarks, None
        tracking = previous is not None
        fit = self._landmark_fit
        lm = fit.fit(gray, previous.box()) if tracking else fit.refine(gray, box_from_ellipse(face))
        if lm is None:
            return None
        res.landmarks = lm.points
        pair = EyePair(lm.right_eye, lm.left_eye)
        if not plausible_pair(pair, face, acquiring=not tracking):
            return None
        if not tracking:
            if res.localizer == LOCALIZER_SKIN and not self._haar_confirms(gray, face):
                return None
            if self.calibration is None:
                self._provisional_templates(gray, pair)
        scored = self._correlate(gray, pair, (0.1, 0.1), c.min_correlation)
        if scored is None:
            return None
        self._landmarks, self._landmark_source = lm, res.localizer
        return EyePair(pair.right, pair.left, scored.score)

    def _anchors(self) -> List[EyePair]:
        """Where the eyes were last known to be: the last plausible pair, the neutral pose.

        Re-acquisition after a rejected estimate or an occlusion starts there (the user sits
        in the same place); the corner clusters alone may offer only brows and glasses rims.
        """
        out = [] if self._last_good is None else [self._last_good]
        if self.calibration is not None:
            out.append(EyePair(self.calibration.right_eye, self.calibration.left_eye))
        return out

    def _haar_eyes(self, face: Ellipse, shot: np.ndarray) -> Optional[EyePair]:
        """Acquisition check: the eye cascades, on the frame as shot (not equalized)."""
        found = self._haar.eyes(shot, face)
        if found is None:
            return None
        pair = EyePair(found[0], found[1])
        return pair if plausible_pair(pair, face, acquiring=True) else None

    def _provisional_templates(self, gray: np.ndarray, pair: EyePair) -> None:
        """Before calibration, track with templates cut from this very frame (any face works)."""
        cal = Calibration.capture(gray, pair.right, pair.left, np.eye(3))
        if cal is not None:
            self._templates = (cal.right_template, cal.left_template)
            self._template_distance = cal.eye_distance_px

    def _curved_angle(self) -> float:
        """The curved face shape's skin angle at the eyes (rad), for eye_foreshortening."""
        return float(np.radians(self.config.eye_surface_angle_deg))

    def _correlate(self, gray: np.ndarray, around: EyePair, reach: Tuple[float, float],
                   threshold: float) -> Optional[EyePair]:
        """Template search for both eyes within ±reach·search_radius·distance of ``around``.

        The user's own templates are neutral views: they are foreshortened for the turn just
        seen, as the face's shape (flat or curved, FaceShapeEvidence) implies.
        """
        dist = around.distance
        templates = self._template_for(dist)
        r = self.config.search_radius * dist
        radius = (max(2, int(round(reach[0] * r))), max(2, int(round(reach[1] * r))))
        beta = self._yaw.last_beta if self.calibration is not None else 0.0
        curved = self._curved_angle()
        shape = self._face_shape
        was_curved, both = shape.curved, shape.wants(beta)
        angles = (curved, 0.0) if was_curved else (0.0, curved)   # the face's shape first
        first = self._match_pair(gray, around, templates, radius,
                                 eye_foreshortening(beta, angles[0]))
        if first.score >= threshold and not both:
            return first
        if not shape.turned(beta):               # unturned: both shapes are the same template
            return first if first.score >= threshold else None
        second = self._match_pair(gray, around, templates, radius,
                                  eye_foreshortening(beta, angles[1]))
        if both and max(first.score, second.score) >= threshold:
            # a frame where only one shape clears the bar is the strongest evidence of all
            shape.add((first.score - second.score) * (1.0 if was_curved else -1.0))
            if shape.curved != was_curved:           # this frame decided it: the other shape
                first, second = second, first
        if first.score >= threshold:
            return first
        agreed = self._agreeing(first, second, threshold)
        if agreed is not None:
            return agreed
        return self._each_eye_best(gray, around, radius, beta, templates, (first, second),
                                   threshold)

    def _each_eye_best(self, gray: np.ndarray, around: EyePair, radius: Tuple[int, int],
                       beta: float, templates: Tuple[np.ndarray, np.ndarray],
                       tried: Tuple[EyePair, EyePair], threshold: float) -> Optional[EyePair]:
        """A turned frame neither shape matched: each eye's best match, also at its own size.

        Two things fail together at a far turn (astro_c, glasses, 17-20° at 30 fps: the track
        was lost for 40 frames, until the head came back to 10°). A curved head does not
        foreshorten one way: the near eye's surroundings keep the flat look while the far
        eye's are squeezed (flat 0.69 / 0.42, curved 0.62 / 0.66; each eye's better match
        within 0.3 px of its iris). And the pair is nearer together by cos β while the eyes
        are no smaller, so templates rescaled for its distance are shrunk in height too (0.9,
        correlations 0.64 / 0.62 -> 0.50 / 0.53). Only here, where the frame would be lost:
        as the first choice, the own-size templates moved messi's turns (ρ fit 1.67 -> 1.89).
        The two eyes must move alike from ``around`` (a rigid head): without that, a board
        entering the frame took one eye 4.6 px onto its edge, a valid 7.8° error (astro_b).
        """
        matches = list(tried)
        own = self._template_for(around.distance / max(np.cos(beta), 0.5))
        if own[0].shape != templates[0].shape:
            matches += [self._match_pair(gray, around, own, radius, eye_foreshortening(beta, a))
                        for a in (0.0, self._curved_angle())]
        right = max(matches, key=lambda p: p.scores[0])
        left = max(matches, key=lambda p: p.scores[1])
        score = min(right.scores[0], left.scores[1])
        if score < threshold:
            return None
        moved = (right.right - around.right) - (left.left - around.left)
        if np.hypot(*moved) > EACH_EYE_RIGID * around.distance:
            return None                  # one eye jumped: an occluder's edge, not the head
        return EyePair(right.right, left.left, score, (right.scores[0], left.scores[1]))

    def _agreeing(self, first: EyePair, second: EyePair, threshold: float) -> Optional[EyePair]:
        """The face's own shape just under the bar, where the other clears it at the same place.

        Glasses at a 20 deg turn (astro_c at 640x480): the curved template peaked at 0.49-0.55
        on single frames while the flat one found the same eyes at 0.6; each such miss cost the
        frame and, twice in a row, the track. Two widths of the user's template peaking within
        ``shape_agreement`` eye distances of each other locate the eye; the face's own shape
        still gives the position, so the estimate does not jump between shapes.
        """
        c = self.config
        tol = c.shape_agreement * first.distance
        if second.score < threshold or first.score < c.shape_agreement_floor \
                or _apart(first, second) > tol:
            return None
        return first

    @staticmethod
    def _match_pair(gray: np.ndarray, around: EyePair, templates: Tuple[np.ndarray, np.ndarray],
                    radius: Tuple[int, int], scales: Tuple[float, float]) -> EyePair:
        """Both eyes' best matches; the pair's score is the lower eye's peak (-1: no match)."""
        found, scores = [], []
        for centre, tmpl, scale in zip((around.right, around.left), templates, scales):
            pos, score = match_template(gray, foreshortened(tmpl, scale), centre, radius)
            found.append(pos)
            scores.append(score if pos is not None else -1.0)
        if found[0] is None or found[1] is None:
            return EyePair(around.right, around.left, -1.0, (-1.0, -1.0))
        return EyePair(found[0], found[1], float(min(scores)), (scores[0], scores[1]))
