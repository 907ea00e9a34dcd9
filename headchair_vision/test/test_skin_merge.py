"""A skin-coloured object touching the head makes the skin region round: the Haar face is the face.

Found on a camera none of the bench's sets used (gt_cases.OTHER_CAMERAS[0]: 640x480, f 700 px,
700 mm, cluttered background): behind the astronaut's hair a skin-coloured disc joined the face,
and the moments ellipse (280 x 245 px) was twice the face's width. The true eyes (60 px apart)
were then too close together for it, a pair on the hair (91 px apart, 77 px above the eyes)
passed instead, and in a sweep from the first frame 10 frames were valid more than 10° off.
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from headchair_vision.core.face_localization import ROUND_REGION
from headchair_vision.core.faces import FACES
from headchair_vision.core.gt_cases import CAMERAS, OTHER_CAMERAS, GTCase
from headchair_vision.core.gt_eval import evaluate_case
from headchair_vision.core.head_scene import HeadScene, render_head_with_truth
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import Pose, RenderConfig, render_frame
from headchair_vision.core.skin import equalized_luminance, skin_face
from headchair_vision.core.tracking import EyeStatus

SEED = 101          # the astronaut's sweep_first_frame in gt_cases.other_camera_cases


def _scene() -> HeadScene:
    return HeadScene(RenderConfig(seed=SEED, **OTHER_CAMERAS[0][1]), face='astronaut')


def test_the_eyes_are_found_on_a_face_merged_with_a_skin_coloured_disc():
    cv2.setNumThreads(1)
    scene = _scene()
    img, truth = render_head_with_truth(scene, Pose(), 0)
    merged, _ = skin_face(img, 4)
    assert merged.l1 < ROUND_REGION * merged.l2          # the region the check is for
    proc = FrameProcessor()
    res = proc.process(img, 0.0, scene.camera.camera_matrix)
    assert (res.right_status, res.left_status) == (EyeStatus.MEASURED,) * 2
    d = float(np.hypot(*(truth.iris_px[1] - truth.iris_px[0])))
    seen = np.array([res.right_eye, res.left_eye])
    assert np.abs(seen - truth.iris_px).max() <= 0.064 * d, (seen, truth.iris_px)


def test_no_frame_of_the_sweep_is_valid_more_than_10_degrees_off(tmp_path):
    """The whole sweep through headchair_estimate (before: 10 frames, up to 15.1° off)."""
    cv2.setNumThreads(1)
    score = evaluate_case(GTCase('astronaut/sweep', _scene(), 'sweep_first_frame', 10.0),
                          tmp_path)
    assert score.wrong_total == 0
    assert score.max('beta_p_deg') <= 3.0 and score.coverage('beta_p_deg') == 100.0


@pytest.mark.parametrize('camera', [0, 1, 3])
def test_a_head_over_its_neck_is_never_checked(camera):
    """Every face at neutral on the set's cameras: the region is too tall for the check.

    (Camera 2's skin-coloured wall gives no plausible skin face; the Haar face is used there
    anyway.)
    """
    for name in FACES:
        img, _ = render_head_with_truth(HeadScene(RenderConfig(**CAMERAS[camera][1]), face=name),
                                        Pose(), 0)
        e, _ = skin_face(img, max(1, img.shape[1] // 160))
        assert e.l1 >= 1.15 * ROUND_REGION * e.l2, (name, e.l1 / e.l2)


@pytest.mark.parametrize('background', ['cluttered', 'plain', 'noisy'])
@pytest.mark.parametrize('size', [(320, 240, 300.0), (640, 480, 600.0)])
def test_a_flat_face_photo_keeps_its_own_region(background, size):
    """The project's flat face card has no neck, so its region is round, but it is the face.

    Its Haar face is 0.67-0.75 of the region's width (0.53 where a disc joined the head): the
    region stays the face, as run.sh's default render and the older tests expect.
    """
    w, h, f = size
    for yaw in (0.0, 20.0):
        img = render_frame(RenderConfig(width=w, height=h, focal_px=f, background=background),
                           Pose(yaw_deg=yaw))
        region, _ = skin_face(img, max(1, w // 160))
        assert region.l1 < ROUND_REGION * region.l2          # checked ...
        proc = FrameProcessor()
        assert proc._face_inside(equalized_luminance(img), region) is None   # ... and kept
