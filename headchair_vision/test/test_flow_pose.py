"""Flow tracking and accumulated flow pose on exactly rendered textured planes; drift control."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from headchair_vision.core.errors import FrameError
from headchair_vision.core.flow_pose import AxisAnchor, FlowPoseConfig, FlowPoseEstimator
from headchair_vision.core.flow_synth import face_patch_points, render_plane
from headchair_vision.core.flow_track import FlowTrackConfig, track_points

F = 300.0
SIZE = (320, 240)
PP = (160.0, 120.0)
DEG = math.pi / 180.0


@pytest.fixture(scope='module')
def texture() -> np.ndarray:
    rng = np.random.default_rng(7)
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (200, 160)).astype(np.float32), (0, 0), 2.0)
    tex = cv2.normalize(tex, None, 20, 235, cv2.NORM_MINMAX)
    return tex.astype(np.uint8)


def _corners(gray: np.ndarray) -> np.ndarray:
    pts = cv2.goodFeaturesToTrack(gray, 80, 0.01, 5, mask=(gray > 0).astype(np.uint8))
    return pts.reshape(-1, 2)


def _run(texture, poses, slide=None):
    head = face_patch_points(1)
    est = FlowPoseEstimator()
    est.start()
    out = []
    for i, pose in enumerate(poses):
        s = (0.0, 0.0, 0.0) if slide is None else slide[i]
        img = render_plane(texture, head, *pose, F, SIZE, slide_mm=s)
        out.append(est.update(img, _corners(img), F, PP, None, 600.0))
    return out


def test_lk_forward_backward_rejects_occluded_points(texture):
    """A 2 px shift is measured to < 0.1 px; points that a blank patch covers are rejected."""
    a = texture[20:180, 10:150].copy()
    b = np.roll(a, 2, axis=1)
    b[:, :40] = 128  # occluder over the left quarter in the second frame
    pts = cv2.goodFeaturesToTrack(a, 60, 0.01, 5).reshape(-1, 2)
    pts = pts[(pts[:, 0] > 8) & (pts[:, 0] < 130)]
    flow = track_points(a, b, pts, FlowTrackConfig())
    assert flow.p0.shape[0] >= 0.5 * (pts[:, 0] > 45).sum()
    assert np.all(flow.p0[:, 0] > 30)  # nothing survives under the occluder
    np.testing.assert_allclose(np.median(flow.p1 - flow.p0, axis=0), [2.0, 0.0], atol=0.1)


def test_lk_rejects_bad_frames(texture):
    """Mismatched shapes or dtypes are a FrameError, not a crash inside OpenCV."""
    with pytest.raises(FrameError, match='uint8 grey'):
        track_points(texture, texture[:100], np.zeros((3, 2)))


@pytest.mark.parametrize('axis', [0, 1])
def test_accumulated_angles_follow_a_rendered_sweep(texture, axis):
    """A 0 -> 12 -> -12 deg sweep in 0.75 deg steps (yaw or pitch) is tracked to within 0.4 deg."""
    ramp = np.concatenate([np.arange(0, 12, 0.75), np.arange(12, -12, -0.75)]) * DEG
    poses = [tuple(v if k == axis else 0.0 for k in range(3)) for v in ramp]
    out = _run(texture, poses)
    got = np.array([(p.alpha, p.beta)[axis] for p in out])
    other = np.array([(p.beta, p.alpha)[axis] for p in out])
    assert np.max(np.abs(got - ramp)) < 0.4 * DEG
    assert np.max(np.abs(other)) < 0.3 * DEG
    assert all(p.tracked for p in out[1:])


def test_pure_slide_reads_as_yaw_of_slide_over_pivot(texture):
    """A 4 mm sideways slide is, to first order, a turn: beta_f ~ 4/100 rad (documented limit)."""
    slide = [(0.25 * i, 0.0, 0.0) for i in range(17)]
    out = _run(texture, [(0.0, 0.0, 0.0)] * 17, slide)
    assert out[-1].beta == pytest.approx(0.04, rel=0.2)


def test_lost_flow_bridges_short_gaps_and_invalidates_long_ones(texture):
    """Two blank frames are bridged (the next flow spans them); five make the angles invalid."""
    head = face_patch_points(1)
    est = FlowPoseEstimator(FlowPoseConfig(max_lost_frames=3))
    est.start()
    blank = np.zeros(SIZE[::-1], np.uint8)
    frames = [render_plane(texture, head, 0, b * DEG, 0, F, SIZE) for b in (0, 1, 2)]
    est.update(frames[0], _corners(frames[0]), F, PP, None, 600.0)
    assert not est.update(blank, None, F, PP, None, 600.0).valid[1]  # bridged, not published
    est.update(blank, None, F, PP, None, 600.0)
    pose = est.update(frames[1], _corners(frames[1]), F, PP, None, 600.0)
    assert pose.tracked and pose.valid[1]
    assert pose.beta == pytest.approx(1.0 * DEG, abs=0.1 * DEG)
    for _ in range(5):
        pose = est.update(blank, None, F, PP, None, 600.0)
    assert not pose.valid[1] and not pose.tracked


def test_survivors_are_reused_when_no_new_corners(texture):
    """With no fresh corners (face detector failed) the tracked points keep the flow going."""
    head = face_patch_points(1)
    est = FlowPoseEstimator()
    est.start()
    for i in range(6):
        img = render_plane(texture, head, 0, 0.5 * i * DEG, 0, F, SIZE)
        pose = est.update(img, _corners(img) if i == 0 else None, F, PP, None, 600.0)
    assert pose.tracked and pose.beta == pytest.approx(2.5 * DEG, abs=0.15 * DEG)


def test_paper_reset_sets_beta_f_to_zero_when_beta_p_is_zero():
    """Both eyes measured and beta_p ~ 0: beta_f := 0 whatever it drifted to (paper section 2.3)."""
    anchor = AxisAnchor()
    angle, _, ok = anchor.apply(3.0 * DEG, 1e-4, 0.2 * DEG, 1e-5, trusted=True, flow_valid=True)
    assert angle == 0.0 and ok
    angle, _, _ = anchor.apply(3.0 * DEG, 1e-4, 0.2 * DEG, 1e-5, trusted=False, flow_valid=True)
    assert angle == 3.0 * DEG


def test_paper_reset_does_not_erase_a_nod_the_eyes_did_not_follow():
    """An absolute pitch of ~0 far from the flow's is a disagreement, not the paper's reset.

    An eye pair stuck on the eyebrows as the head nodded 15° reads α ≈ 0; before, α_f := 0 on
    that frame.
    """
    anchor = AxisAnchor()
    angle, _, ok = anchor.apply(15.0 * DEG, 1e-4, 0.2 * DEG, 1e-5, trusted=True, flow_valid=True)
    assert angle == 15.0 * DEG and ok
    angle, _, _ = anchor.apply(3.0 * DEG, 1e-4, 0.2 * DEG, 1e-5, trusted=True, flow_valid=True)
    assert angle == 0.0                # within the gate the paper's reset still applies


def test_a_10_fps_nod_is_tracked_and_a_10_fps_turn_step_is_not(texture):
    """Pitch steps of 5.3° a frame at 10 fps (a 15° nod in 0.3 s) are flow, not a lost frame.

    The same step in yaw keeps the paper's 5° limit, and at 30 fps both do.
    """
    head = face_patch_points(1)

    def final(axis: int, dt: float):
        est = FlowPoseEstimator()
        est.start()
        for v in (0.0, 5.3, 10.6, 15.0):
            pose = tuple(v * DEG if k == axis else 0.0 for k in range(3))
            img = render_plane(texture, head, *pose, F, SIZE)
            out = est.update(img, _corners(img), F, PP, None, 600.0, dt)
        return out

    nod = final(0, 0.1)
    assert nod.tracked and nod.valid[0]
    assert nod.alpha == pytest.approx(15.0 * DEG, abs=1.0 * DEG)
    assert not final(1, 0.1).tracked
    assert not final(0, 1.0 / 30.0).tracked


def test_reanchoring_bounds_drift_and_ignores_outliers():
    """Beta_f drifting 0.5 deg/s stays within 0.4 deg of a trusted beta_p; wild beta_p is gated."""
    anchor = AxisAnchor(gain=0.05)
    truth, flow, var = 10.0 * DEG, 10.0 * DEG, 0.0
    for _ in range(30 * 60):
        flow += 0.5 * DEG / 30.0
        flow, var, _ = anchor.apply(flow, var, truth, 1e-5, trusted=True, flow_valid=True)
    assert abs(flow - truth) < 0.4 * DEG
    before = flow
    flow, _, _ = anchor.apply(flow, var, truth + 30 * DEG, 1e-5, trusted=True, flow_valid=True)
    assert flow == before
    for _ in range(anchor.snap_frames):
        flow, _, _ = anchor.apply(flow, var, truth + 30 * DEG, 1e-5, trusted=True, flow_valid=True)
    assert flow == truth + 30 * DEG  # a persistent disagreement snaps to the absolute estimate


def test_invalid_flow_is_initialised_from_trusted_absolute():
    """After a long loss the flow angle restarts from the trusted absolute value."""
    angle, var, ok = AxisAnchor().apply(0.0, 0.0, 7.0 * DEG, 2e-5, trusted=True, flow_valid=False)
    assert (angle, var, ok) == (7.0 * DEG, 2e-5, True)
