"""Ground-truth renderer: a real frontal face photo as a plane that turns about a neck pivot.

The face (scikit-image's public-domain ``astronaut()`` NASA portrait) is texture-mapped onto a
plane at ``face_distance_mm`` in front of a pinhole camera; the plane rotates by known yaw and
pitch about a pivot ``pivot_behind_mm`` behind the eye plane (a head turns about the neck, not
about the eyes). One ``cv2.warpPerspective`` with the plane-induced homography renders a frame,
so the eye positions and angles are known exactly: the reference for every accuracy test.

Camera frame: x right, y down, z forward (OpenCV). β > 0 turns the head to the user's OWN left
(the image's right), α > 0 tilts the head forward (the eyes move down in the image).
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Optional, Tuple

import cv2
import numpy as np

from .errors import VisionError
from .homography import head_rotation

# Pupil centres in the 512x512 astronaut photo (px), measured as the centroid of the darkest
# pixels near OpenCV's Haar eye detections: the user's right eye is on the image's left.
ASTRONAUT_RIGHT_EYE_PX = (203.0, 99.5)
ASTRONAUT_LEFT_EYE_PX = (246.6, 101.8)
# Elliptical crop of the head (hair, face, chin) in the photo: centre, semi-axes (px).
_HEAD_CENTRE_PX = (225.0, 112.0)
_HEAD_AXES_PX = (74.0, 84.0)

BACKGROUNDS = ('plain', 'noisy', 'cluttered', 'skin')
NOISE_FRAMES = 16   # a live render's independent sensor-noise images, cycled (0.5 s at 30 fps)


@dataclasses.dataclass(frozen=True)
class RenderConfig:
    """Camera, head geometry and image-quality settings of a rendered sequence."""

    width: int = 320
    height: int = 240
    focal_px: float = 300.0
    face_distance_mm: float = 600.0        # camera to eye plane at neutral pose
    pivot_behind_mm: float = 100.0         # rotation centre behind the eye plane (neck)
    eye_distance_mm: float = 63.0          # inter-pupillary distance the photo is scaled to
    face_offset_mm: Tuple[float, float] = (0.0, -15.0)   # eye midpoint from optical axis (x, y)
    background: str = 'cluttered'
    noise_sigma: float = 0.0               # additive Gaussian noise (grey levels)
    gamma: float = 1.0                     # output = 255 * (input / 255) ** gamma
    jpeg_quality: int = 0                  # 0: no compression; else JPEG round trip quality
    seed: int = 0
    principal_px: Optional[Tuple[float, float]] = None   # (cx, cy); None: the image centre

    def __post_init__(self) -> None:
        if self.background not in BACKGROUNDS:
            raise VisionError(f'background must be one of {BACKGROUNDS}, got {self.background!r}')
        if self.width < 16 or self.height < 16 or self.focal_px <= 0:
            raise VisionError('image size must be >= 16 px and focal_px > 0')

    @property
    def camera_matrix(self) -> np.ndarray:
        """Pinhole K (principal point at the image centre unless ``principal_px`` is set)."""
        cx, cy = self.principal_px or (self.width / 2.0, self.height / 2.0)
        return np.array([[self.focal_px, 0.0, cx],
                         [0.0, self.focal_px, cy],
                         [0.0, 0.0, 1.0]])


@dataclasses.dataclass(frozen=True)
class Pose:
    """Head pose of one rendered frame (degrees) and the scene conditions."""

    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    gain: float = 1.0
    face_visible: bool = True
    eyes_closed: bool = False
    shift_mm: Tuple[float, float] = (0.0, 0.0)   # extra translation of the whole head (x, y)
    roll_deg: float = 0.0          # head roll (3D head renderer); > 0 toward the user's right
    board: float = 0.0             # board in front of the face (3D head renderer): 0 none, 1 covers


def _pivot_camera(cfg: RenderConfig, pose: Pose) -> np.ndarray:
    ox, oy = cfg.face_offset_mm
    return np.array([ox + pose.shift_mm[0], oy + pose.shift_mm[1],
                     cfg.face_distance_mm + cfg.pivot_behind_mm])


def head_points_camera(cfg: RenderConfig, pose: Pose, pts_head_mm: np.ndarray) -> np.ndarray:
    """Camera coordinates (mm) of points in the head frame (eye-midpoint origin, z=0 plane)."""
    pts = np.atleast_2d(np.asarray(pts_head_mm, float))
    rel = pts - np.array([0.0, 0.0, cfg.pivot_behind_mm])     # relative to the pivot
    rot = head_rotation(np.radians(pose.pitch_deg), np.radians(pose.yaw_deg))
    return rel @ rot.T + _pivot_camera(cfg, pose)


def project(cfg: RenderConfig, pts_cam_mm: np.ndarray) -> np.ndarray:
    """Pinhole projection of camera-frame points to pixels (N, 2)."""
    p = np.atleast_2d(pts_cam_mm) @ cfg.camera_matrix.T
    return p[:, :2] / p[:, 2:3]


def eye_points_head_mm(cfg: RenderConfig) -> np.ndarray:
    """Head-frame pupil positions: row 0 the user's right eye (image left), row 1 the left eye."""
    half = cfg.eye_distance_mm / 2.0
    return np.array([[-half, 0.0, 0.0], [half, 0.0, 0.0]])


def true_eye_pixels(cfg: RenderConfig, pose: Pose) -> np.ndarray:
    """Ground-truth image positions (px) of the right and left pupils, shape (2, 2)."""
    return project(cfg, head_points_camera(cfg, pose, eye_points_head_mm(cfg)))


@functools.lru_cache(maxsize=2)
def _face_texture(eyes_closed: bool) -> Tuple[np.ndarray, np.ndarray]:
    """BGR astronaut photo (optionally with painted-shut eyes) and its soft head mask."""
    from skimage import data

    tex = cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR)
    h, w = tex.shape[:2]
    mask = np.zeros((h, w), np.uint8)
    cv2.ellipse(mask, (int(_HEAD_CENTRE_PX[0]), int(_HEAD_CENTRE_PX[1])),
                (int(_HEAD_AXES_PX[0]), int(_HEAD_AXES_PX[1])), 0, 0, 360, 255, -1)
    mask = cv2.GaussianBlur(mask, (9, 9), 3)
    if eyes_closed:
        tex = _close_eyes(tex)
    return tex, mask


def _close_eyes(tex: np.ndarray) -> np.ndarray:
    """Paint each eye shut: eyelid skin sampled above the eye plus a dark lash line."""
    out = tex.copy()
    for ex, ey in (ASTRONAUT_RIGHT_EYE_PX, ASTRONAUT_LEFT_EYE_PX):
        cx, cy = int(round(ex)), int(round(ey))
        lid = tex[cy - 12:cy - 8, cx - 4:cx + 5].reshape(-1, 3).mean(axis=0)
        patch = np.zeros(out.shape[:2], np.uint8)
        cv2.ellipse(patch, (cx, cy), (12, 6), 0, 0, 360, 255, -1)
        patch = cv2.GaussianBlur(patch, (5, 5), 1.5).astype(np.float32)[..., None] / 255.0
        out = (out * (1 - patch) + lid[None, None, :] * patch).astype(np.uint8)
        cv2.ellipse(out, (cx, cy + 1), (11, 3), 0, 10, 170, (40, 35, 45), 1, cv2.LINE_AA)
    return out


def _texture_to_head_mm(cfg: RenderConfig) -> np.ndarray:
    """3x3 affine from photo pixels to head-plane mm: eye midpoint at 0, eyes level, 63 mm apart."""
    r = np.array(ASTRONAUT_RIGHT_EYE_PX)
    l_ = np.array(ASTRONAUT_LEFT_EYE_PX)
    d = l_ - r
    scale = cfg.eye_distance_mm / float(np.hypot(*d))
    ang = -np.arctan2(d[1], d[0])                 # de-roll the photo so the eyes are level
    c, s = np.cos(ang) * scale, np.sin(ang) * scale
    mid = (r + l_) / 2.0
    a = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    a[:2, 2] = -a[:2, :2] @ mid
    return a


def plane_homography(cfg: RenderConfig, pose: Pose) -> np.ndarray:
    """Homography photo px -> image px induced by the rotated face plane (x = K [r1 r2 t] X)."""
    rot = head_rotation(np.radians(pose.pitch_deg), np.radians(pose.yaw_deg))
    origin = _pivot_camera(cfg, pose) - cfg.pivot_behind_mm * rot[:, 2]
    h_plane = cfg.camera_matrix @ np.column_stack([rot[:, 0], rot[:, 1], origin])
    return h_plane @ _texture_to_head_mm(cfg)


@functools.lru_cache(maxsize=8)
def background(cfg: RenderConfig) -> np.ndarray:
    """Static background: plain grey-blue wall, noise texture, or cluttered shapes (seeded)."""
    rng = np.random.default_rng(cfg.seed + 1000)
    h, w = cfg.height, cfg.width
    img = np.empty((h, w, 3), np.uint8)
    img[:] = (150, 140, 125)
    if cfg.background == 'noisy':
        img = np.clip(img + rng.normal(0, 25, (h, w, 3)), 0, 255).astype(np.uint8)
    elif cfg.background == 'skin':              # wood panelling: skin-coloured by Eq. 1
        img[:] = (90, 125, 165)
        img = np.clip(img + rng.normal(0, 6, (h, w, 3)), 0, 255).astype(np.uint8)
    elif cfg.background == 'cluttered':
        img[:] = (120, 122, 112)
        for _ in range(40):
            colour = tuple(int(c) for c in rng.integers(0, 256, 3))
            x, y = (int(v) for v in rng.integers(0, [w, h]))
            size = int(rng.integers(6, max(8, w // 6)))
            if rng.random() < 0.5:
                cv2.rectangle(img, (x, y), (x + size, y + size // 2), colour, -1)
            else:
                cv2.circle(img, (x, y), size // 2, colour, -1)
    return img


def render_frame(cfg: RenderConfig, pose: Pose, frame_index: int = 0) -> np.ndarray:
    """Render one BGR uint8 frame of the face at ``pose`` over the configured background."""
    return camera_output(cfg, render_scene(cfg, pose), pose.gain, frame_index)


def render_scene(cfg: RenderConfig, pose: Pose) -> np.ndarray:
    """Float BGR scene before the sensor; a held pose may reuse it (camera_output adds noise)."""
    bg = background(cfg).astype(np.float32)
    if pose.face_visible:
        tex, mask = _face_texture(pose.eyes_closed)
        hom = plane_homography(cfg, pose)
        size = (cfg.width, cfg.height)
        face = cv2.warpPerspective(tex, hom, size, flags=cv2.INTER_LINEAR,
                                   borderMode=cv2.BORDER_CONSTANT)
        alpha = cv2.warpPerspective(mask, hom, size, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT)
        a = alpha.astype(np.float32)[..., None] / 255.0
        img = bg * (1.0 - a) + face.astype(np.float32) * a
    else:
        img = bg
    return img


def camera_output(cfg: RenderConfig, img: np.ndarray, gain: float, frame_index: int,
                  noise: Optional[np.ndarray] = None) -> np.ndarray:
    """What the sensor makes of a float scene: gain, gamma, seeded noise, uint8, JPEG.

    ``noise``: a float32 noise image to add instead of drawing the frame's own (a live source
    that cannot afford 6 ms a frame for it).
    """
    img = img * gain
    if cfg.gamma != 1.0:
        img = 255.0 * np.power(np.clip(img, 0, 255) / 255.0, cfg.gamma)
    if noise is not None:
        img = img + noise
    elif cfg.noise_sigma > 0:
        rng = np.random.default_rng(cfg.seed * 100003 + frame_index)
        img = img + rng.normal(0.0, cfg.noise_sigma, img.shape).astype(np.float32)
    out = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    if cfg.jpeg_quality:
        ok, buf = cv2.imencode('.jpg', out, [cv2.IMWRITE_JPEG_QUALITY, int(cfg.jpeg_quality)])
        if not ok:
            raise VisionError('JPEG encoding failed')
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out


class LiveRenderer:
    """Frames of a live rendered camera: a held pose reuses its scene, noise from a seeded bank.

    A fresh render with freshly drawn noise costs 5.3 ms at 320x240 (CPU time, idle machine; an
    earlier loaded measurement read 12-15 ms); this costs 0.9 ms held and 1.5 ms while turning,
    1.0 ms a frame over the demo's drive. On a 2-core machine running the whole graph beside the
    camera every share counts: a starved vision node publishes late poses and the chair rightly
    stops, which is neither the fault a test injects nor what a real camera costs.
    """

    def __init__(self, config: RenderConfig) -> None:
        self.config = config
        self._scene: Optional[Tuple[Pose, np.ndarray]] = None
        self._noise: Optional[np.ndarray] = None

    def frame(self, pose: Pose, index: int) -> np.ndarray:
        """The BGR uint8 frame number ``index`` of the head at ``pose``."""
        if self._scene is None or self._scene[0] != pose:
            self._scene = (pose, render_scene(self.config, pose))
        scene = self._scene[1]
        noise = None
        if self.config.noise_sigma > 0:
            if self._noise is None or self._noise.shape[1:] != scene.shape:
                rng = np.random.default_rng(self.config.seed)
                self._noise = rng.normal(0.0, self.config.noise_sigma,
                                         (NOISE_FRAMES,) + scene.shape).astype(np.float32)
            noise = self._noise[index % NOISE_FRAMES]
        return camera_output(self.config, scene, pose.gain, index, noise)


def eyes_in_frame(cfg: RenderConfig, pose: Pose, margin_px: float = 4.0) -> bool:
    """True when the face is visible and both pupils project inside the image."""
    if not pose.face_visible:
        return False
    e = true_eye_pixels(cfg, pose)
    inside = (e[:, 0] >= margin_px) & (e[:, 0] < cfg.width - margin_px)
    inside &= (e[:, 1] >= margin_px) & (e[:, 1] < cfg.height - margin_px)
    return bool(inside.all())


def frontal_frame(cfg: Optional[RenderConfig] = None) -> np.ndarray:
    """A neutral frontal render (default template source)."""
    return render_frame(cfg or RenderConfig(background='plain'), Pose())
