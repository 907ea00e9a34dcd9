"""Face photos and face variants that texture the 3D ground-truth head (core.head3d).

Real photos are loaded from the installed package that ships them, never copied into the
repository: scikit-image's ``astronaut()`` (NASA portrait of Eileen Collins, public domain) and
OpenCV's ``messi5.jpg`` sample (Debian package ``opencv-doc``, OpenCV's Apache-2.0/BSD sample
data). Too few frontal faces ship with packages, so the remaining faces are *variants* that change
what an eye localiser and a geometric model depend on: where the eyes sit in the face (spacing),
skin tone, eyebrows, glasses, and (through :class:`headchair_vision.core.head3d.HeadShape`) the
head and face shape, the eye depth and the nose. Mirroring or dimming alone would not be a new face.

Every face is a :class:`FaceTexture`: a BGR photo plus the pixel positions of both iris centres,
which the renderer maps onto the 3D eye positions, so the true iris centres are known exactly.
"""
from __future__ import annotations

import dataclasses
import functools
import pathlib
from typing import Callable, Dict, Optional, Tuple

import cv2
import numpy as np

from .errors import VisionError

OPENCV_DOC_DATA = pathlib.Path('/usr/share/doc/opencv-doc/examples/data')


class FaceUnavailable(VisionError):
    """A face's photo is not installed (the message says which package ships it)."""


@dataclasses.dataclass(frozen=True)
class FaceTexture:
    """A photo ready for texturing: BGR image, iris centres (px), head ellipse (px)."""

    image: np.ndarray
    right_eye_px: Tuple[float, float]      # the user's right eye: image left
    left_eye_px: Tuple[float, float]
    head_centre_px: Tuple[float, float]
    head_axes_px: Tuple[float, float]

    @property
    def eye_distance_px(self) -> float:
        return float(np.hypot(self.left_eye_px[0] - self.right_eye_px[0],
                              self.left_eye_px[1] - self.right_eye_px[1]))


@dataclasses.dataclass(frozen=True)
class FaceEdit:
    """Changes that make a different face out of a photo (all neutral by default).

    eye_spacing: factor on the distance between the eyes inside the face (1.1: 10 % wider set);
    skin_lightness / skin_warmth: factor on L* and shift of b* of skin pixels (CIELAB);
    brow_strength: 0 none, 1 dark thick eyebrows painted above the eyes; mirror: left-right flip.
    """

    eye_spacing: float = 1.0
    skin_lightness: float = 1.0
    skin_warmth: float = 0.0
    brow_strength: float = 0.0
    mirror: bool = False


@dataclasses.dataclass(frozen=True)
class FaceSpec:
    """A named face: where its photo comes from, its licence, landmarks and edits."""

    name: str
    photo: str                       # key of PHOTOS
    edit: FaceEdit = FaceEdit()
    shape: Tuple[Tuple[str, float], ...] = ()      # HeadShape overrides as (field, value)
    glasses: bool = False
    description: str = ''
    shirt_bgr: Tuple[int, int, int] = (120, 70, 40)


@dataclasses.dataclass(frozen=True)
class Photo:
    """A real photo shipped by a package: loader, source, licence, measured landmarks."""

    load: Callable[[], np.ndarray]
    source: str
    licence: str
    right_eye_px: Tuple[float, float]
    left_eye_px: Tuple[float, float]
    head_centre_px: Tuple[float, float]
    head_axes_px: Tuple[float, float]
    crop: Optional[Tuple[int, int, int, int]] = None     # x0, y0, x1, y1 before landmarks
    stretch_x: float = 1.0           # horizontal frontalisation of a turned face (about the crop)


def _astronaut() -> np.ndarray:
    try:
        from skimage import data
    except ImportError:                                   # pragma: no cover - setup installs it
        raise FaceUnavailable('face photo astronaut needs scikit-image') from None
    return cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR)


def _opencv_sample(name: str) -> Callable[[], np.ndarray]:
    def load() -> np.ndarray:
        path = OPENCV_DOC_DATA / name
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise FaceUnavailable(f'{path} is missing: install the Debian package opencv-doc '
                                  '(scripts/setup.sh does when it is absent)')
        return img
    return load


# Landmarks measured on the photos: iris centre = centroid of the darkest pixels of the eye,
# checked by eye on 8x enlargements; the messi5 face is turned ~25 deg and is frontalised by a
# horizontal stretch of its crop so that its eye spacing matches its face width. messi5's eyes
# look sideways and are 12 px apart: its labels are the middles of the eye openings, and its
# dark blobs lie inward of them (0.23 and 0.06 eye distances; docs/accuracy.md, Faces).
PHOTOS: Dict[str, Photo] = {
    'astronaut': Photo(_astronaut, 'scikit-image skimage.data.astronaut() (NASA, Eileen Collins)',
                       'public domain (NASA photograph)', (203.0, 99.5), (246.6, 101.8),
                       (225.0, 112.0), (74.0, 84.0)),
    'messi': Photo(_opencv_sample('messi5.jpg'),
                   'OpenCV sample data messi5.jpg, Debian package opencv-doc '
                   '(/usr/share/doc/opencv-doc/examples/data)',
                   'distributed with OpenCV samples under Apache-2.0 / BSD-3-Clause '
                   '(Debian opencv-doc copyright file)',
                   (38.6, 42.0), (50.7, 41.0), (43.9, 45.0), (24.0, 35.0),
                   crop=(200, 66, 280, 146), stretch_x=1.25),
}


def _photo_texture(key: str) -> FaceTexture:
    ph = PHOTOS[key]
    img = ph.load()
    if ph.crop is not None:
        x0, y0, x1, y1 = ph.crop
        img = img[y0:y1, x0:x1]
    if ph.stretch_x != 1.0:
        img = cv2.resize(img, None, fx=ph.stretch_x, fy=1.0, interpolation=cv2.INTER_CUBIC)
    s = ph.stretch_x

    def sx(p: Tuple[float, float]) -> Tuple[float, float]:
        return ((p[0] + 0.5) * s - 0.5, p[1])
    return FaceTexture(img, sx(ph.right_eye_px), sx(ph.left_eye_px), sx(ph.head_centre_px),
                       (ph.head_axes_px[0] * s, ph.head_axes_px[1]))


def _widen_eyes(tex: FaceTexture, factor: float) -> FaceTexture:
    """Move each eye region apart by a smooth displacement field (the face around stays)."""
    if factor == 1.0:
        return tex
    img = tex.image
    h, w = img.shape[:2]
    r, l_ = np.array(tex.right_eye_px), np.array(tex.left_eye_px)
    d = tex.eye_distance_px
    shift = (factor - 1.0) * d / 2.0
    axis = (l_ - r) / d
    sigma = 0.32 * d
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)

    def displacement(px: np.ndarray, py: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        gx = np.zeros_like(px)
        gy = np.zeros_like(py)
        for centre, sign in ((r, -1.0), (l_, 1.0)):
            g = np.exp(-((px - centre[0]) ** 2 + (py - centre[1]) ** 2) / (2 * sigma ** 2))
            gx += sign * shift * axis[0] * g
            gy += sign * shift * axis[1] * g
        return gx, gy
    dx, dy = displacement(xx, yy)
    out = cv2.remap(img, xx - dx, yy - dy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)

    def moved(e: np.ndarray) -> Tuple[float, float]:
        p = e.astype(np.float64).copy()
        for _ in range(30):                  # output point p with p - disp(p) = e
            gx, gy = displacement(np.array([p[0]]), np.array([p[1]]))
            p = e + np.array([gx[0], gy[0]])
        return float(p[0]), float(p[1])
    return dataclasses.replace(tex, image=out, right_eye_px=moved(r), left_eye_px=moved(l_))


def _skin_mask(img: np.ndarray) -> np.ndarray:
    """Soft mask (0..1) of skin-coloured pixels (YCrCb box, blurred)."""
    ycc = cv2.cvtColor(img, cv2.COLOR_BGR2YCrCb)
    m = cv2.inRange(ycc, (40, 135, 80), (250, 180, 130))
    return cv2.GaussianBlur(m, (0, 0), 2.0).astype(np.float32) / 255.0


def _retone(tex: FaceTexture, lightness: float, warmth: float) -> FaceTexture:
    if lightness == 1.0 and warmth == 0.0:
        return tex
    img = tex.image
    lab = cv2.cvtColor(img, cv2.COLOR_BGR2LAB).astype(np.float32)
    m = _skin_mask(img)
    lab[..., 0] = lab[..., 0] * (1 + m * (lightness - 1))
    lab[..., 2] = lab[..., 2] + m * warmth
    out = cv2.cvtColor(np.clip(lab, 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR)
    return dataclasses.replace(tex, image=out)


def _paint_brows(tex: FaceTexture, strength: float) -> FaceTexture:
    """Dark, thick eyebrows: a soft arch above each eye blended toward dark brown."""
    if strength <= 0:
        return tex
    img = tex.image.astype(np.float32)
    d = tex.eye_distance_px
    mask = np.zeros(img.shape[:2], np.uint8)
    for (ex, ey), tilt in ((tex.right_eye_px, 8), (tex.left_eye_px, -8)):
        c = (int(round(ex * 4)), int(round((ey - 0.34 * d) * 4)))
        cv2.ellipse(mask, c, (int(0.24 * d * 4), int(0.05 * d * 4)), tilt, 180, 360, 255,
                    max(1, int(0.05 * d * 4)), cv2.LINE_AA, shift=2)
    a = cv2.GaussianBlur(mask, (0, 0), max(0.6, 0.025 * d)).astype(np.float32)[..., None]
    a = a / 255.0 * min(1.0, strength)
    brown = np.array([25.0, 30.0, 40.0], np.float32)
    out = img * (1 - a) + brown * a
    return dataclasses.replace(tex, image=np.clip(out, 0, 255).astype(np.uint8))


def _mirror(tex: FaceTexture) -> FaceTexture:
    w = tex.image.shape[1]

    def fx(p: Tuple[float, float]) -> Tuple[float, float]:
        return (w - 1 - p[0], p[1])
    return FaceTexture(tex.image[:, ::-1].copy(), fx(tex.left_eye_px), fx(tex.right_eye_px),
                       fx(tex.head_centre_px), tex.head_axes_px)


@functools.lru_cache(maxsize=16)
def face_texture(spec: FaceSpec) -> FaceTexture:
    """The edited photo of a face and its iris centres (cached; the image is read-only)."""
    if spec.photo not in PHOTOS:
        raise VisionError(f'unknown photo {spec.photo!r}; known: {sorted(PHOTOS)}')
    tex = _photo_texture(spec.photo)
    e = spec.edit
    if e.mirror:
        tex = _mirror(tex)
    tex = _widen_eyes(tex, e.eye_spacing)
    tex = _retone(tex, e.skin_lightness, e.skin_warmth)
    tex = _paint_brows(tex, e.brow_strength)
    tex.image.setflags(write=False)
    return tex


def _shape(**kw: float) -> Tuple[Tuple[str, float], ...]:
    return tuple(sorted(kw.items()))


FACES: Dict[str, FaceSpec] = {f.name: f for f in (
    FaceSpec('astronaut', 'astronaut', description='the photo as shipped, average head'),
    FaceSpec('messi', 'messi', shape=_shape(eye_depth_mm=11.0, nose_mm=20.0),
             description='second real photo: low resolution, downcast eyes, dark hair',
             shirt_bgr=(60, 40, 150)),
    FaceSpec('astro_b', 'astronaut',
             FaceEdit(eye_spacing=1.14, skin_lightness=0.55, skin_warmth=10.0, brow_strength=0.9),
             shape=_shape(half_width_mm=68.0, half_height_mm=118.0, eye_depth_mm=14.0,
                          nose_mm=24.0, flatness=2.2),
             description='wide-set deep eyes, dark skin, heavy brows, long narrow head',
             shirt_bgr=(200, 200, 205)),
    FaceSpec('astro_c', 'astronaut',
             FaceEdit(eye_spacing=0.9, skin_lightness=1.12, skin_warmth=-6.0, mirror=True),
             shape=_shape(half_width_mm=82.0, half_height_mm=100.0, eye_depth_mm=6.0,
                          nose_mm=15.0, flatness=3.0),
             glasses=True,
             description='close-set shallow eyes, pale skin, glasses, round wide head, mirrored',
             shirt_bgr=(40, 110, 60)),
    FaceSpec('messi_b', 'messi', FaceEdit(skin_lightness=0.7, skin_warmth=6.0, brow_strength=0.7,
                                          eye_spacing=1.08),
             shape=_shape(half_width_mm=72.0, half_height_mm=112.0, eye_depth_mm=9.0, nose_mm=22.0),
             glasses=True,
             description='second photo with darker skin, brows, wider eyes and glasses',
             shirt_bgr=(35, 35, 38)),
)}


def face(name: str) -> FaceSpec:
    """The FaceSpec called ``name`` (clear error listing the known ones)."""
    if name not in FACES:
        raise VisionError(f'unknown face {name!r}; known: {sorted(FACES)}')
    return FACES[name]
