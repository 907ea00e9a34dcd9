"""The iris centre inside a matched eye patch: the point β_p can use instead of the patch centre.

The eye template's best match is the centre of a whole patch (lids, corners, skin at several
depths on a curved head), and as the head turns that centre does not stay on the iris: on the
3D heads the tracked pair foreshortened 0.1-0.4 px more than the irises at a 20° hold. That is
small for β_p directly, but the per-user geometry reads ρ = pivot / IPD from the foreshortening
(about 2 px at 20° and 320x240), so the fit came out 6-8 % low (astronaut, pivot 80 mm: 74.7
mm fitted) and every turn read 6-8 % large. The iris is a dark disc on the eyeball's front, the
very point the two-eye model (homography.py) and the ground truth are about; its darkness-
weighted centroid follows it within 1.1 px, 0.5 px on average, from a match 1.8 px off on those
heads (test_iris.py).

It is not a point on every face: on a low-resolution photo with slit eyes (messi) the darkest
pixels are lashes and lid shadow, and that track fits the rigid model worse than the patch
centre does. Which point an input gets is decided by that fit (offline_calibration).
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

IRIS_REACH = 0.12      # window half-size, in eye distances (an iris radius is ~0.095 of one)
IRIS_DARKEST = 25.0    # percentile of the window below which a pixel counts as iris


def iris_centre(gray: np.ndarray, centre: np.ndarray, eye_distance_px: float
                ) -> Optional[np.ndarray]:
    """Darkness-weighted centroid (px) of the darkest quarter of a window around ``centre``.

    None when the window leaves the image, is uniform, or its darkest quarter is one flat grey
    level (a saturated shadow: measured on dark skin in equalized JPEG frames, where a centroid
    of that patch fitted the head model worse than no refinement).
    """
    h = max(2, int(round(IRIS_REACH * eye_distance_px)))
    x, y = int(round(float(centre[0]))), int(round(float(centre[1])))
    if x - h < 0 or y - h < 0 or x + h + 1 > gray.shape[1] or y + h + 1 > gray.shape[0]:
        return None
    win = gray[y - h:y + h + 1, x - h:x + h + 1].astype(np.float32)
    level = float(np.percentile(win, IRIS_DARKEST))
    if float(win.max()) - level < 1.0:
        return None
    weight = np.clip(level - win, 0.0, None)
    total = float(weight.sum())
    if total <= 0.0:        # a flat dark quarter (saturated shadow): no centre to tell
        return None
    offsets = np.arange(-h, h + 1, dtype=np.float32)
    return np.array([x + float(weight.sum(axis=0) @ offsets) / total,
                     y + float(weight.sum(axis=1) @ offsets) / total])


def iris_pair(gray: np.ndarray, right: np.ndarray, left: np.ndarray
              ) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """Both irises of a matched eye pair, or None if either has none."""
    distance = float(np.linalg.norm(np.asarray(left, float) - np.asarray(right, float)))
    r, le = iris_centre(gray, right, distance), iris_centre(gray, left, distance)
    return None if r is None or le is None else (r, le)


def template_iris_offset(template: np.ndarray, eye_distance_px: float) -> np.ndarray:
    """Where the iris sits in a neutral eye template, relative to its centre (px).

    A calibration stores its templates cut at the neutral eyes, so the neutral iris positions
    follow from any calibration, also a saved or a recorded one (no extra field).
    """
    centre = np.array([(template.shape[1] - 1) / 2.0, (template.shape[0] - 1) / 2.0])
    found = iris_centre(template, centre, eye_distance_px)
    return np.zeros(2) if found is None else found - centre


def neutral_irises(right_eye: np.ndarray, left_eye: np.ndarray,
                   templates: Tuple[np.ndarray, np.ndarray], eye_distance_px: float
                   ) -> Tuple[np.ndarray, np.ndarray]:
    """A calibration's neutral eyes moved onto the irises its templates show."""
    return (np.asarray(right_eye, float) + template_iris_offset(templates[0], eye_distance_px),
            np.asarray(left_eye, float) + template_iris_offset(templates[1], eye_distance_px))
