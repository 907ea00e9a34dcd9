"""Frames and ground truth of a face on the 3D head (core.head3d) in a scene.

A :class:`HeadScene` is the camera and image settings (core.render.RenderConfig: intrinsics,
distance, off-axis offset, IPD, pivot, background, noise, JPEG, gamma), the face
(core.faces) with its head shape, glasses, a blur, and optionally a key light that shades the
head by its own relief. :func:`render_head` draws one frame for a
core.render.Pose (yaw, pitch, roll, gain, face in/out, board, shift) and :func:`head_truth` gives
what an evaluation needs: the projected true iris centres and whether each one is visible (in the
frame, not behind the nose, not behind the board).
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Optional, Tuple

import cv2
import numpy as np

from .faces import FaceSpec, FaceTexture, face, face_texture
from .head3d import (DepthMaps, HeadPlacement, HeadShape, cast, depth_maps, iris_points_head,
                     placement, project)
from .render import Pose, RenderConfig, background, camera_output

_BOARD_DEPTH = 0.55         # board plane at this fraction of the face distance


@dataclasses.dataclass(frozen=True)
class HeadScene:
    """Camera + face + head: everything fixed over a sequence."""

    camera: RenderConfig = RenderConfig()
    face: str = 'astronaut'
    shape: Optional[HeadShape] = None        # None: the face's own shape
    glasses: Optional[bool] = None           # None: the face's own choice
    blur_sigma: float = 0.6                  # optics (px at 320 wide, scaled with the width)
    body: bool = True                        # neck and shoulders below the head
    # A key light fixed to the camera: (azimuth, elevation, ambient). Azimuth in degrees from the
    # camera axis, > 0 on the user's left (image right); elevation > 0 from above; ambient the
    # share of light that reaches every surface. None: the photo's own lighting only.
    light: Optional[Tuple[float, float, float]] = None

    @property
    def spec(self) -> FaceSpec:
        return face(self.face)

    @property
    def head_shape(self) -> HeadShape:
        if self.shape is not None:
            return self.shape
        return HeadShape(**dict(self.spec.shape))

    @property
    def wears_glasses(self) -> bool:
        return self.spec.glasses if self.glasses is None else self.glasses


@dataclasses.dataclass(frozen=True)
class HeadTruth:
    """Ground truth of one frame: true iris centres (px, row 0 the user's right eye)."""

    iris_px: np.ndarray              # (2, 2)
    iris_visible: np.ndarray         # (2,) bool: in the frame and not occluded
    iris_depth_mm: np.ndarray        # (2,) camera z

    @property
    def eyes_visible(self) -> int:
        return int(self.iris_visible.sum())


def _photo_to_head(tex: FaceTexture, ipd_mm: float) -> np.ndarray:
    """2x3 affine head (x, y) mm -> photo px: photo irises onto (±ipd/2, 0)."""
    r, l_ = np.array(tex.right_eye_px), np.array(tex.left_eye_px)
    d = l_ - r
    scale = float(np.hypot(*d)) / ipd_mm                     # px per mm
    ang = np.arctan2(d[1], d[0])
    c, s = np.cos(ang) * scale, np.sin(ang) * scale
    mid = (r + l_) / 2.0
    return np.array([[c, -s, mid[0]], [s, c, mid[1]]])


def _rays(cfg: RenderConfig, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    k = cfg.camera_matrix
    return np.stack([(xs - k[0, 2]) / k[0, 0], (ys - k[1, 2]) / k[1, 1], np.ones_like(xs)], 1)


def _bbox(cfg: RenderConfig, maps: DepthMaps, place: HeadPlacement
          ) -> Optional[Tuple[int, int, int, int]]:
    b = maps.bound
    corners = np.array([[x, y, z] for x in b[0:2] for y in b[2:4] for z in (b[4] - 15, b[5])])
    cam = place.to_camera(corners)
    if (cam[:, 2] <= 1.0).any():
        return None
    px = project(cfg, cam)
    x0, y0 = np.floor(px.min(0)).astype(int)
    x1, y1 = np.ceil(px.max(0)).astype(int) + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, cfg.width), min(y1, cfg.height)
    return None if x0 >= x1 or y0 >= y1 else (x0, y0, x1, y1)


def _board_edge_x(cfg: RenderConfig, place: HeadPlacement, maps: DepthMaps, board: float) -> float:
    """Image x of the right edge of a board sliding in from the left at ``board`` in [0, 1]."""
    b = maps.bound
    cam = place.to_camera(np.array([[b[0], 0, 0], [b[1], 0, 0]]))
    left, right = project(cfg, cam)[:, 0]
    span = right - left
    return float(left - 0.15 * span + board * 1.3 * span)


def _glasses(cfg: RenderConfig, shape: HeadShape, place: HeadPlacement, img: np.ndarray,
             depth: np.ndarray) -> None:
    """Thin dark frames (rims, bridge, temples) with a lens tint, depth-tested, in place."""
    e = cfg.eye_distance_mm / 2.0
    z_lens = -12.0
    t = np.linspace(0, 2 * np.pi, 240, endpoint=False)
    pts = []
    for sign in (-1.0, 1.0):
        cx = sign * (e + 1.0)
        ring = np.stack([cx + 23.0 * np.sign(np.cos(t)) * np.abs(np.cos(t)) ** 0.7,
                         2.0 + 16.0 * np.sign(np.sin(t)) * np.abs(np.sin(t)) ** 0.8,
                         np.full_like(t, z_lens)], 1)
        pts.append(ring)
        u = np.linspace(0, 1, 160)[:, None]
        start = np.array([sign * (e + 24.0), -6.0, z_lens])
        end = np.array([sign * shape.half_width_mm * 1.02, -8.0, z_lens + 95.0])
        pts.append(start + u * (end - start))
    u = np.linspace(-1, 1, 60)
    bridge_y = -6.0 - 3.0 * (1 - u ** 2)
    pts.append(np.stack([u * (e - 22.0), bridge_y, np.full_like(u, z_lens - 2)], 1))
    cam = place.to_camera(np.concatenate(pts))
    px = project(cfg, cam)
    h, w = depth.shape
    xi, yi = np.round(px[:, 0]).astype(int), np.round(px[:, 1]).astype(int)
    ok = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
    ok[ok] &= cam[ok, 2] < depth[yi[ok], xi[ok]] + 2.0
    mask = np.zeros((h, w), np.uint8)
    mask[yi[ok], xi[ok]] = 255
    thick = max(1, int(round(2.2 * cfg.focal_px / cfg.face_distance_mm)))
    if thick > 1:
        mask = cv2.dilate(mask, np.ones((thick, thick), np.uint8))
    for ring in pts[0:3:2]:
        poly = np.round(project(cfg, place.to_camera(ring))).astype(np.int32)
        lens = np.zeros((h, w), np.uint8)
        cv2.fillPoly(lens, [poly], 255)
        sel = lens > 0
        img[sel] = img[sel] * 0.9 + 12.0                         # tint and a faint reflection
    img[mask > 0] = (30.0, 28.0, 26.0)


@functools.lru_cache(maxsize=16)
def _skin_colour(spec: FaceSpec) -> np.ndarray:
    """Median colour of both cheeks (below the eyes): the neck gets the face's skin."""
    tex = face_texture(spec)
    d = tex.eye_distance_px
    patches = []
    for ex, ey in (tex.right_eye_px, tex.left_eye_px):
        x0, y0 = int(ex - 0.12 * d), int(ey + 0.45 * d)
        patches.append(tex.image[y0:y0 + max(2, int(0.25 * d)), x0:x0 + max(2, int(0.25 * d))])
    return np.median(np.concatenate([p.reshape(-1, 3) for p in patches]), axis=0).astype(
        np.float32)


def _body(cfg: RenderConfig, scene: HeadScene, shape: HeadShape, pose: Pose, img: np.ndarray,
          depth: np.ndarray) -> None:
    """Neck (shaded cylinder) and torso (shirt) fixed below the pivot: they do not turn."""
    ox = cfg.face_offset_mm[0] + pose.shift_mm[0]
    oy = cfg.face_offset_mm[1] + pose.shift_mm[1]
    z = cfg.face_distance_mm + cfg.pivot_behind_mm
    k = cfg.camera_matrix
    h, w = depth.shape
    x_mm = ((np.arange(w, dtype=np.float32) - k[0, 2]) / k[0, 0] * z - ox)[None, :]
    y_mm = ((np.arange(h, dtype=np.float32) - k[1, 2]) / k[1, 1] * z - oy)[:, None]
    r_neck = 0.7 * shape.half_width_mm
    neck = (np.abs(x_mm) < r_neck) & (y_mm > 40.0)
    torso = (y_mm > 175.0 + 0.15 * np.abs(x_mm)) & (np.abs(x_mm) < 230.0)
    skin = _skin_colour(scene.spec)
    shade = np.sqrt(np.clip(1.0 - (x_mm / r_neck) ** 2, 0.0, 1.0))[..., None]
    neck_rgb = np.broadcast_to(skin * (0.55 + 0.4 * shade), (1, w, 3))[0]
    img[neck] = np.broadcast_to(neck_rgb[None], (h, w, 3))[neck]
    fold = 0.85 + 0.15 * np.cos(x_mm[0] / 230.0)
    shirt = np.array(scene.spec.shirt_bgr, np.float32) * fold[:, None]
    img[torso] = np.broadcast_to(shirt[None], (h, w, 3))[torso]
    depth[neck | torso] = z


def render_head(scene: HeadScene, pose: Pose, frame_index: int = 0) -> np.ndarray:
    """One BGR uint8 frame of the head at ``pose`` (camera noise/JPEG as in core.render)."""
    img, _ = _render_linear(scene, pose)
    return camera_output(scene.camera, img, pose.gain, frame_index)


def render_head_with_truth(scene: HeadScene, pose: Pose, frame_index: int = 0
                           ) -> Tuple[np.ndarray, HeadTruth]:
    """The frame and its ground truth from one ray cast."""
    img, depth = _render_linear(scene, pose)
    return camera_output(scene.camera, img, pose.gain, frame_index), _truth(scene, pose, depth)


@functools.lru_cache(maxsize=4)
def _render_linear(scene: HeadScene, pose: Pose) -> Tuple[np.ndarray, np.ndarray]:
    """Noise-free float image and depth buffer (cached: holds repeat the same pose)."""
    img, depth = _render_uncached(scene, pose)
    img.setflags(write=False)
    depth.setflags(write=False)
    return img, depth


def _render_uncached(scene: HeadScene, pose: Pose) -> Tuple[np.ndarray, np.ndarray]:
    cfg = scene.camera
    img = background(cfg).astype(np.float32)
    depth = np.full((cfg.height, cfg.width), np.inf)
    if not pose.face_visible:
        return img, depth
    shape = scene.head_shape
    maps = depth_maps(shape, cfg.eye_distance_mm)
    place = placement(cfg, shape, pose)
    if scene.body:
        _body(cfg, scene, shape, pose, img, depth)
    box = _bbox(cfg, maps, place)
    if box is not None:
        x0, y0, x1, y1 = box
        ys, xs = np.mgrid[y0:y1, x0:x1].astype(np.float64)
        rays = _rays(cfg, xs.ravel(), ys.ravel())
        hit, t = cast(maps, place, rays)
        if hit.any():
            p = place.to_head(rays[hit] * t[hit, None])
            aff = _photo_to_head(face_texture(scene.spec), cfg.eye_distance_mm)
            u = aff[0, 0] * p[:, 0] + aff[0, 1] * p[:, 1] + aff[0, 2]
            v = aff[1, 0] * p[:, 0] + aff[1, 1] * p[:, 1] + aff[1, 2]
            tex = face_texture(scene.spec).image.astype(np.float32)
            colour = _sample(tex, u.astype(np.float32), v.astype(np.float32))
            sub = img[y0:y1, x0:x1].reshape(-1, 3)
            if scene.light is not None:
                colour *= _lit(scene.light, rays, t, hit, (y1 - y0, x1 - x0))[hit, None]
            sub[hit] = colour
            img[y0:y1, x0:x1] = sub.reshape(y1 - y0, x1 - x0, 3)
            dsub = depth[y0:y1, x0:x1].reshape(-1)
            dsub[hit] = t[hit]
            depth[y0:y1, x0:x1] = dsub.reshape(y1 - y0, x1 - x0)
        if scene.wears_glasses:
            _glasses(cfg, shape, place, img, depth)
    sigma = scene.blur_sigma * cfg.width / 320.0
    if sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    if pose.board > 0:
        edge = _board_edge_x(cfg, place, maps, pose.board)
        xe = int(np.clip(np.ceil(edge), 0, cfg.width))
        if xe > 0:
            rng = np.random.default_rng(7)
            card = np.array([70.0, 110.0, 150.0]) + rng.normal(0, 6, (cfg.height, xe, 1))
            img[:, :xe] = card
            depth[:, :xe] = _BOARD_DEPTH * cfg.face_distance_mm
    return img, depth


def _lit(light: Tuple[float, float, float], rays: np.ndarray, t: np.ndarray, hit: np.ndarray,
         shape: Tuple[int, int]) -> np.ndarray:
    """Per-ray brightness factor of a Lambertian head under a key light, 1 where it faces the lens.

    The photos carry their own, roughly frontal lighting; a light from one side makes the far
    cheek and eye socket darker and shifts the shading across the face as the head turns, which
    a template cut at the neutral pose does not see (a window or a desk lamp beside the user).
    Normals come from the depth buffer's neighbours; where a neighbour is off the head (the
    outline) the factor stays 1.
    """
    az, el, ambient = np.radians(light[0]), np.radians(light[1]), float(light[2])
    to_light = np.array([np.sin(az) * np.cos(el), -np.sin(el), -np.cos(az) * np.cos(el)])
    pts = np.full((len(t), 3), np.nan)
    pts[hit] = rays[hit] * t[hit, None]
    dy, dx = np.gradient(pts.reshape(*shape, 3), axis=(0, 1))
    normal = np.cross(dy, dx)                      # toward the camera: z < 0 on the face
    with np.errstate(invalid='ignore', divide='ignore'):
        normal /= np.linalg.norm(normal, axis=2, keepdims=True)
        lambert = np.clip(normal @ to_light, 0.0, None)
    frontal = ambient + (1.0 - ambient) * max(float(-to_light[2]), 0.0)
    factor = (ambient + (1.0 - ambient) * lambert) / frontal
    return np.where(np.isfinite(factor), factor, 1.0).reshape(-1).astype(np.float32)


def _sample(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    from .head3d import _sample as sample_map
    return sample_map(img, u, v, 0.0)


def _truth(scene: HeadScene, pose: Pose, depth: np.ndarray) -> HeadTruth:
    cfg = scene.camera
    shape = scene.head_shape
    place = placement(cfg, shape, pose)
    cam = place.to_camera(iris_points_head(cfg))
    px = project(cfg, cam)
    visible = np.zeros(2, bool)
    if pose.face_visible:
        inside = ((px[:, 0] >= 0) & (px[:, 0] < cfg.width)
                  & (px[:, 1] >= 0) & (px[:, 1] < cfg.height))
        hit, t = cast(depth_maps(shape, cfg.eye_distance_mm), place, _rays(cfg, px[:, 0], px[:, 1]))
        visible = inside & hit & (np.abs(t - cam[:, 2]) < 1.5)
        for i in np.flatnonzero(visible):                       # board in front of the iris?
            xi, yi = int(px[i, 0]), int(px[i, 1])
            visible[i] = depth[yi, xi] > cam[i, 2] - 30.0
    return HeadTruth(px, visible, cam[:, 2])


def head_truth(scene: HeadScene, pose: Pose) -> HeadTruth:
    """Ground truth alone (renders once to know the board and self-occlusion)."""
    return _truth(scene, pose, _render_linear(scene, pose)[1])
