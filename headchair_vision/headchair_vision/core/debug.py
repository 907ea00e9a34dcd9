"""Debug overlay like the paper's Figs. 2-5: face ellipse, corners, clusters, eyes and β_p."""
from __future__ import annotations

import cv2
import numpy as np

from .pipeline import LOCALIZER_HAAR, FrameResult
from .tracking import EyeStatus

_EYE_COLOURS = {EyeStatus.MEASURED: (0, 255, 0), EyeStatus.PREDICTED: (0, 200, 255)}


def draw_debug(bgr: np.ndarray, res: FrameResult) -> np.ndarray:
    """A copy of ``bgr`` with the pipeline's intermediate results drawn on it."""
    out = bgr.copy()
    if res.skin_region is not None:
        contours, _ = cv2.findContours(res.skin_region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        k = res.skin_downscale
        cv2.drawContours(out, [c * k for c in contours], -1, (255, 0, 255), 1)
    e = res.ellipse
    if res.face_found and e is not None:
        colour = (255, 128, 0) if res.localizer == LOCALIZER_HAAR else (0, 255, 255)
        cv2.ellipse(out, (int(round(e.cx)), int(round(e.cy))),
                    (max(1, int(e.l1 / 2)), max(1, int(e.l2 / 2))),
                    float(np.degrees(e.angle)), 0, 360, colour, 1, cv2.LINE_AA)
    for x, y in res.corners:
        cv2.circle(out, (int(x), int(y)), 1, (0, 0, 255), -1)
    for x, y in res.clusters:
        cv2.drawMarker(out, (int(x), int(y)), (255, 0, 0), cv2.MARKER_CROSS, 7, 1)
    for pos, status in ((res.right_eye, res.right_status), (res.left_eye, res.left_status)):
        if pos is not None:
            cv2.circle(out, (int(round(pos[0])), int(round(pos[1]))), 4,
                       _EYE_COLOURS.get(status, (128, 128, 128)), 1, cv2.LINE_AA)
    text = (f'beta_p {np.degrees(res.beta_p):+5.1f} deg' if res.valid
            else 'beta_p --' if res.calibrated or not res.face_found else 'calibrating')
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return out
