"""Ground truth on a curved 3D head: a face photo on a head solid, ray cast through a pinhole.

The flat card of core.render turns about the very pivot the estimator assumes, so it can only
confirm the estimator's own model. Here the head is a solid: a super-ellipsoid skull whose front
carries a generic face relief (eye sockets with eyeballs, brow ridge, nose, cheeks, lips), and it
turns (yaw β, pitch α, roll γ, REP 103 signs) about a neck pivot behind (and optionally below) the
eyes. Every pixel's ray is marched through the solid (vectorised over the pixels, no per-pixel
Python), so self-occlusion, foreshortening and the nose crossing the far eye are what a camera
would see. The photo is projected onto the relief along the viewing axis of its frontal pose,
which is how a frontal photo relates to the face it shows; its iris centres sit on the eyeballs'
front points, so the true iris centres are known in 3D and projected exactly.

Head frame (mm): origin midway between the iris centres, x toward the image right at neutral
(the user's left), y down, z away from the camera. Camera frame: OpenCV (x right, y down, z
forward).
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Tuple

import cv2
import numpy as np

from .render import Pose, RenderConfig

_GRID_MM = 0.5              # resolution of the depth maps
_FAR = 1.0e4                # "no surface" depth outside the head's footprint


@dataclasses.dataclass(frozen=True)
class HeadShape:
    """Shape of the head solid and face relief (mm); IPD and pivot come from RenderConfig.

    eye_depth_mm: how far the iris centres sit behind the nasal bridge (deep-set vs prominent
    eyes); flatness: exponent of the horizontal cross-section (2 ellipse, 3+ flatter face).
    """

    half_width_mm: float = 75.0
    half_height_mm: float = 108.0
    half_depth_mm: float = 98.0
    centre_above_eyes_mm: float = 12.0
    flatness: float = 2.6
    eye_depth_mm: float = 10.0
    nose_mm: float = 20.0
    eyeball_radius_mm: float = 12.0
    pivot_below_mm: float = 0.0             # neck pivot below the eye line (0: level with it)


def rotation(yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """Head-to-camera rotation R_β R_α R_γ: β > 0 user's left, α > 0 forward, γ > 0 user's right.

    γ is REP 103 roll about the user's forward axis (-z of the camera): the head leans toward
    the user's right shoulder.
    """
    b, a, g = np.radians([yaw_deg, pitch_deg, roll_deg])
    r_b = np.array([[np.cos(b), 0.0, -np.sin(b)], [0.0, 1.0, 0.0], [np.sin(b), 0.0, np.cos(b)]])
    r_a = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
    r_g = np.array([[np.cos(g), np.sin(g), 0.0], [-np.sin(g), np.cos(g), 0.0], [0.0, 0.0, 1.0]])
    return r_b @ r_a @ r_g


@dataclasses.dataclass(frozen=True)
class DepthMaps:
    """Front and back surface depth z(x, y) of the head solid on a regular grid (head frame)."""

    front: np.ndarray           # float32 (rows: y, cols: x); _FAR outside the footprint
    back: np.ndarray            # float32; -_FAR outside
    x0: float
    y0: float
    zc: float                   # skull centre depth
    bound: Tuple[float, float, float, float, float, float]   # x, y, z min/max of the solid

    def index(self, x: np.ndarray, y: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        return ((x - self.x0) / _GRID_MM).astype(np.float32), ((y - self.y0) / _GRID_MM).astype(
            np.float32)


def _g(u: np.ndarray, s: float) -> np.ndarray:
    return np.exp(-0.5 * (u / s) ** 2)


@functools.lru_cache(maxsize=16)
def depth_maps(shape: HeadShape, ipd_mm: float) -> DepthMaps:
    """The solid's surfaces: super-ellipsoid skull plus face relief (eyeballs, nose, brows...)."""
    a, b, c = shape.half_width_mm, shape.half_height_mm, shape.half_depth_mm
    yc = -shape.centre_above_eyes_mm
    xs = np.arange(-a, a + _GRID_MM, _GRID_MM)
    ys = np.arange(yc - b, yc + b + _GRID_MM, _GRID_MM)
    x, y = np.meshgrid(xs, ys)
    s = np.abs(x / a) ** shape.flatness + ((y - yc) / b) ** 2
    inside = s < 1.0
    root = np.sqrt(np.clip(1.0 - s, 0.0, None))
    s0 = (yc / b) ** 2
    zc = -shape.eye_depth_mm + c * np.sqrt(1.0 - s0)          # base surface at the nasal bridge
    base = zc - c * root
    q = ipd_mm / 63.0                                            # relief scales with the face
    e = ipd_mm / 2.0
    relief = np.zeros_like(base)
    eyes_x = (-e, e)
    for ex in eyes_x:                                            # sockets: surface behind cornea
        zb = float(zc - c * np.sqrt(max(0.0, 1.0 - abs(ex / a) ** shape.flatness - s0)))
        relief += max(0.0, 2.5 - zb) * _g(x - ex, 12.5 * q) * _g(y + 1.0 * q, 8.5 * q)
    relief -= 3.0 * _g(x, 28.0 * q) * _g(y + 13.0 * q, 4.0 * q)          # brow ridge
    y_tip = 44.0 * q
    u = np.clip((y + 4.0 * q) / (y_tip + 4.0 * q), 0.0, 1.0)
    width = (4.5 + 7.5 * u) * q
    profile = shape.nose_mm * u ** 1.3 * np.where(y > y_tip, _g(y - y_tip, 5.0 * q), 1.0)
    relief -= (profile + 1.5 * (y < y_tip) * (y > -4.0 * q)) * _g(x, width)         # nose
    for ex in eyes_x:
        relief -= 3.5 * _g(x - 1.1 * ex, 13.0 * q) * _g(y - 25.0 * q, 11.0 * q)        # cheeks
    relief -= 4.0 * _g(x, 20.0 * q) * _g(y - 70.0 * q, 9.0 * q)                        # lips
    relief -= 3.0 * _g(x, 16.0 * q) * _g(y - 100.0 * q, 10.0 * q)                      # chin
    fade = np.clip(1.0 - s, 0.0, 1.0) ** 0.25                     # relief only on the front
    front = base + relief * fade
    r = shape.eyeball_radius_mm
    for ex in eyes_x:                                            # eyeballs: front point at z = 0
        d2 = (x - ex) ** 2 + y ** 2
        ball = np.where(d2 < r * r, r - np.sqrt(np.clip(r * r - d2, 0.0, None)), _FAR)
        front = np.minimum(front, ball)
    back = zc + c * root
    front = np.where(inside, front, _FAR).astype(np.float32)
    back = np.where(inside, back, -_FAR).astype(np.float32)
    zmin = float(front[inside].min())
    return DepthMaps(front, back, float(xs[0]), float(ys[0]), float(zc),
                     (-a, a, yc - b, yc + b, zmin, zc + c))


@dataclasses.dataclass(frozen=True)
class HeadPlacement:
    """Where the head is: pivot in head and camera coordinates, and the rotation."""

    rot: np.ndarray
    pivot_head: np.ndarray
    pivot_cam: np.ndarray

    def to_camera(self, pts_head: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(pts_head) - self.pivot_head) @ self.rot.T + self.pivot_cam

    def to_head(self, pts_cam: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(pts_cam) - self.pivot_cam) @ self.rot + self.pivot_head


def placement(cfg: RenderConfig, shape: HeadShape, pose: Pose) -> HeadPlacement:
    """At neutral the eye midpoint is at (face_offset + shift, face_distance) in the camera."""
    pivot_head = np.array([0.0, shape.pivot_below_mm, cfg.pivot_behind_mm])
    eyes_cam = np.array([cfg.face_offset_mm[0] + pose.shift_mm[0],
                         cfg.face_offset_mm[1] + pose.shift_mm[1], cfg.face_distance_mm])
    return HeadPlacement(rotation(pose.yaw_deg, pose.pitch_deg, pose.roll_deg), pivot_head,
                         eyes_cam + pivot_head)


def iris_points_head(cfg: RenderConfig) -> np.ndarray:
    """3D iris centres in the head frame: row 0 the user's right eye (image left), row 1 left."""
    e = cfg.eye_distance_mm / 2.0
    return np.array([[-e, 0.0, 0.0], [e, 0.0, 0.0]])


def project(cfg: RenderConfig, pts_cam: np.ndarray) -> np.ndarray:
    p = np.atleast_2d(pts_cam) @ cfg.camera_matrix.T
    return p[:, :2] / p[:, 2:3]


def _sample(img: np.ndarray, mx: np.ndarray, my: np.ndarray, border: float) -> np.ndarray:
    """Bilinear samples of a float32 map at N points (remap needs 2D maps under 32k wide)."""
    n = mx.size
    if n == 0:
        return np.zeros((0,) + img.shape[2:], np.float32)
    cols = min(n, 4096)
    rows = -(-n // cols)
    gx = np.zeros(rows * cols, np.float32)
    gy = np.zeros(rows * cols, np.float32)
    gx[:n] = mx.ravel()
    gy[:n] = my.ravel()
    out = cv2.remap(img, gx.reshape(rows, cols), gy.reshape(rows, cols), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=border)
    return out.reshape(-1)[:n] if img.ndim == 2 else out.reshape(-1, img.shape[2])[:n]


def _inside(maps: DepthMaps, p: np.ndarray) -> np.ndarray:
    """Whether head-frame points (..., 3) are inside the solid."""
    ix, iy = maps.index(p[..., 0].ravel(), p[..., 1].ravel())
    z = p[..., 2].ravel()
    ok = (z >= _sample(maps.front, ix, iy, _FAR)) & (z <= _sample(maps.back, ix, iy, -_FAR))
    return ok.reshape(p.shape[:-1])


def _march(maps: DepthMaps, o: np.ndarray, d: np.ndarray, t0: np.ndarray, t1: np.ndarray,
           step: float, chunk: int = 8) -> Tuple[np.ndarray, np.ndarray]:
    """March all rays from t0 to t1 in ``step`` mm, ``chunk`` samples at a time (rays that hit
    drop out): (hit, t of the first sample inside the solid)."""
    n = len(t0)
    hit = np.zeros(n, bool)
    t_hit = np.full(n, np.inf)
    live = np.flatnonzero(t1 > t0)
    start = t0.astype(np.float32)
    k = np.arange(1, chunk + 1, dtype=np.float32)[None, :] * step
    while live.size:
        ts = start[live, None] + k
        ins = _inside(maps, o + ts[..., None] * d[live, None, :]) & (ts <= t1[live, None] + step)
        got = ins.any(axis=1)
        first = np.argmax(ins, axis=1)
        hit[live[got]] = True
        t_hit[live[got]] = ts[got, first[got]]
        start[live] += chunk * step
        live = live[~got]
        live = live[start[live] < t1[live]]
    return hit, t_hit


def _ellipsoid_span(maps: DepthMaps, o: np.ndarray, d: np.ndarray
                    ) -> Tuple[np.ndarray, np.ndarray]:
    """Entry and exit t of a bounding ellipsoid of the solid (NaN for rays that miss it)."""
    x0, x1, y0, y1, z0, z1 = maps.bound
    centre = np.array([0.0, 0.5 * (y0 + y1), maps.zc])
    axes = np.array([1.15 * x1, 1.05 * 0.5 * (y1 - y0), 1.05 * max(z1 - maps.zc, maps.zc - z0)])
    oc = (o - centre) / axes
    dc = d / axes
    qa = np.einsum('ij,ij->i', dc, dc)
    qb = 2.0 * dc @ oc
    qc = float(oc @ oc) - 1.0
    disc = qb * qb - 4 * qa * qc
    with np.errstate(invalid='ignore'):
        root = np.sqrt(disc)
    return (-qb - root) / (2 * qa), (-qb + root) / (2 * qa)


def cast(maps: DepthMaps, place: HeadPlacement, rays_cam: np.ndarray,
         fine_mm: float = 1.5, fine_depth_mm: float = 75.0, coarse_mm: float = 4.0
         ) -> Tuple[np.ndarray, np.ndarray]:
    """First hit of camera rays (N, 3; z = 1) with the head solid: (hit mask, camera depth).

    Rays are clipped to a bounding ellipsoid, marched in fine steps over the first
    ``fine_depth_mm`` (the face and its relief), coarser behind (grazing rays on the skull's
    sides), and the entry point is refined by bisection.
    """
    o = place.to_head(np.zeros((1, 3)))[0]
    d = rays_cam @ place.rot                                     # head-frame directions
    t_in, t_out = _ellipsoid_span(maps, o, d)
    n = len(rays_cam)
    hit = np.zeros(n, bool)
    t_hit = np.full(n, np.inf)
    idx = np.flatnonzero(np.isfinite(t_in) & (t_out > 1.0))
    t_in = np.maximum(t_in[idx], 1.0)
    t_out = t_out[idx]
    mid = np.minimum(t_in + fine_depth_mm, t_out)
    h1, t1 = _march(maps, o, d[idx], t_in, mid, fine_mm)
    h2, t2 = _march(maps, o, d[idx], mid, t_out, coarse_mm)
    h2 &= ~h1
    hit[idx] = h1 | h2
    t_hit[idx] = np.where(h1, t1, t2)
    steps = np.where(h1, fine_mm, coarse_mm)[hit[idx]]
    idx = np.flatnonzero(hit)
    b = t_hit[idx]
    a = b - steps
    for _ in range(7):                                           # bisection of the entry
        m = 0.5 * (a + b)
        ins = _inside(maps, o + m[:, None] * d[idx])
        b = np.where(ins, m, b)
        a = np.where(ins, a, m)
    t_hit[idx] = b
    return hit, t_hit
