"""Motion-field solver (paper Eq. 22-27) on synthetic flow fields with known rotation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from headchair_vision.core.flow_field import (
    condition_number, motion_field_matrix, pivot_from_face, pivot_map, plane_depths, solve_free,
    solve_pivot, to_head_angles)
from headchair_vision.core.flow_synth import face_patch_points, project_head

F = 300.0
DEG = math.pi / 180.0


def _field(head, pose0, pose1, slide=(0.0, 0.0, 0.0), noise_px=0.0, seed=0):
    p0 = project_head(head, *pose0, F)
    p1 = project_head(head, *pose1, F, slide_mm=slide)
    flow = p1 - p0 + np.random.default_rng(seed).normal(0.0, noise_px, p0.shape)
    return p0, flow


def _pivot(head):
    return pivot_from_face(np.zeros(2), 600.0, F, head.pivot_back_mm)


def test_matrix_rows_match_eq26():
    """Both rows of Eq. 26 are stacked per point, with the paper's entries."""
    a = motion_field_matrix(np.array([10.0]), np.array([-20.0]), F)
    np.testing.assert_allclose(a[0], [-F, 0, 10, -200 / F, -(F * F + 100) / F, -20])
    np.testing.assert_allclose(a[1], [0, -F, -20, (F * F + 400) / F, 200 / F, -10])


@pytest.mark.parametrize('pose', [(1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0), (0.5, -1.5, 0.3),
                                  (-2.0, 2.0, 0.0)])
def test_pivot_model_recovers_rotation_signs_and_size(pose):
    """A known head rotation (deg) about the neck pivot comes back with the project's signs."""
    head = face_patch_points(60)
    p0, flow = _field(head, (0, 0, 0), tuple(v * DEG for v in pose))
    sol = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0)
    # 0.05 deg: composing finite yaw and pitch leaves a second-order roll of ~alpha*beta/2.
    np.testing.assert_allclose(np.degrees(to_head_angles(sol.omega_f)), pose, atol=0.05)


def test_free_lsq_is_ill_conditioned_pivot_is_not():
    """On a face-sized patch (+-40 px, f=300) free Eq. 27 is ill-conditioned, pivot model not."""
    head = face_patch_points(60)
    p0 = project_head(head, 0, 0, 0, F)
    assert np.abs(p0).max() < 41
    a = motion_field_matrix(p0[:, 0], p0[:, 1], F)
    free = condition_number(a)
    pivot = condition_number(a @ pivot_map(_pivot(head), 600.0))
    assert free > 150.0
    assert pivot < 2.0


def test_noise_pivot_model_is_an_order_better_than_free():
    """With 0.1 px flow noise the free solve's yaw scatters > 10x more than the pivot model's."""
    head = face_patch_points(60)
    err_free, err_pivot = [], []
    for seed in range(40):
        p0, flow = _field(head, (0, 0, 0), (0, 1.0 * DEG, 0), noise_px=0.1, seed=seed)
        free = solve_free(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F)
        piv = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0)
        err_free.append(np.degrees(to_head_angles(free.omega_f)[1]) - 1.0)
        err_pivot.append(np.degrees(to_head_angles(piv.omega_f)[1]) - 1.0)
    assert np.std(err_pivot) < 0.03
    assert np.std(err_free) > 10 * np.std(err_pivot)


def test_pivot_covariance_matches_scatter():
    """The reported yaw variance is the real scatter to within a factor 2 (fusion relies on it)."""
    head = face_patch_points(60)
    yaw, var = [], []
    for seed in range(60):
        p0, flow = _field(head, (0, 0, 0), (0, 0.5 * DEG, 0), noise_px=0.1, seed=seed)
        sol = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0)
        yaw.append(to_head_angles(sol.omega_f)[1])
        var.append(sol.covariance[1, 1])
    ratio = np.var(yaw) / np.mean(var)
    assert 0.5 < ratio < 2.0


def test_outliers_are_downweighted():
    """20 % of points moving wildly (blinks, background) shift the yaw by < 0.05 deg."""
    head = face_patch_points(80)
    p0, flow = _field(head, (0, 0, 0), (0, 1.0 * DEG, 0), noise_px=0.05)
    flow[:16] += np.random.default_rng(3).normal(0.0, 4.0, (16, 2))
    sol = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0)
    assert abs(np.degrees(to_head_angles(sol.omega_f)[1]) - 1.0) < 0.05
    assert sol.weights[:16].mean() < 0.5 * sol.weights[16:].mean()


def test_pure_slide_is_read_as_turn_by_pivot_model_and_separated_by_ridge_without_noise():
    """A 5 mm slide: the pivot model reads ~2.9 deg of yaw (ambiguity); a slide term removes it."""
    head = face_patch_points(60)
    p0, flow = _field(head, (0, 0, 0), (0, 0, 0), slide=(5.0, 0.0, 0.0))
    piv = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0)
    yaw_pivot = np.degrees(to_head_angles(piv.omega_f)[1])
    assert yaw_pivot == pytest.approx(np.degrees(5.0 / 100.0), rel=0.05)
    ridge = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0,
                        slide_ridge=100.0)
    assert abs(np.degrees(to_head_angles(ridge.omega_f)[1])) < 0.1
    p0, flow = _field(head, (0, 0, 0), (0, 1.0 * DEG, 0))
    turn = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, _pivot(head), 600.0,
                       slide_ridge=100.0)
    assert np.degrees(to_head_angles(turn.omega_f)[1]) == pytest.approx(1.0, abs=0.05)


def test_turned_head_keeps_neck_fixed():
    """From a 15 deg yaw, a further 1 deg step is still measured right (pivot follows the pose)."""
    head = face_patch_points(60)
    start = (0.0, 15 * DEG, 0.0)
    p0, flow = _field(head, start, (0.0, 16 * DEG, 0.0))
    eye = project_head(head._replace(points_mm=np.zeros((1, 3))), *start, F)[0]
    z = 600.0 + 100.0 * (1 - math.cos(15 * DEG))
    pivot = pivot_from_face(eye, z, F, 100.0, 0.0, 15 * DEG)
    np.testing.assert_allclose(pivot, head.pivot_mm, atol=0.5)
    face = np.array([eye[0] * z / F, eye[1] * z / F, z])
    depths = plane_depths(p0[:, 0], p0[:, 1], F, face, 0.0, 15 * DEG)
    sol = solve_pivot(p0[:, 0], p0[:, 1], flow[:, 0], flow[:, 1], F, pivot, depths)
    assert np.degrees(to_head_angles(sol.omega_f)[1]) == pytest.approx(1.0, abs=0.01)
