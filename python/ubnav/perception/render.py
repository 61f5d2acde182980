"""A rendered camera: what the front or downward camera would see from a true pose.

The scene is the scenario's room: a grey floor, the obstacles as shaded boxes, every AR tag with
its real ArUco pattern (and its white quiet zone) on its obstacle face, and the target (its
marker, or a coloured disc) lying at its height. Polygons are clipped at the camera's near plane
and projected through an ideal pinhole on a canvas large enough for the lens's distortion, drawn
far to near (the boxes do not intersect), then warped through the calibration's distortion into
the image. Exposure gain, Gaussian blur and pixel noise come last, from a seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ubnav.perception.calibration import Calibration
from ubnav.perception.detect import aruco_dictionary
from ubnav.perception.frames import Mounting, world_to_camera

NEAR = 0.02  # m: the near clipping plane
SKY = (175, 175, 175)
FLOOR = (105, 105, 105)
BOX = np.array([150.0, 140.0, 130.0])
LIGHT = np.array([0.3, 0.5, 0.81])
PIXELS_PER_BIT = 24
QUIET_BITS = 1  # white border around a marker, in bits
NOISE_FIELDS, NOISE_SHIFT = 4, 32


@dataclass(frozen=True)
class Marker:
    """A marker in the world: its pattern, centre, axes (columns x, y, z; z out of its face)
    and the side of its black square (m)."""

    dictionary: str
    id: int
    center: np.ndarray
    rotation: np.ndarray
    size: float


@dataclass(frozen=True)
class Disc:
    center: np.ndarray
    diameter: float
    colour_rgb: tuple[int, int, int]


@dataclass(frozen=True)
class Degradation:
    noise_sd: float = 0.0
    blur_sd: float = 0.0
    exposure: float = 1.0
    exposure_sd: float = 0.0


def marker_textures(dictionary: str, marker_id: int) -> tuple[list[np.ndarray], float]:
    """The marker's image with its quiet zone (BGR) at 1 to ``PIXELS_PER_BIT`` pixels per bit,
    and the ratio of the image's side to the black square's. Warping samples the texture
    bilinearly, so the one drawn is about the size it appears: a much larger one would be
    point-sampled, its edges landing up to half a texel off."""
    d = aruco_dictionary(dictionary)
    bits = d.markerSize + 2
    textures = []
    for k in range(1, PIXELS_PER_BIT + 1):
        image = cv2.aruco.generateImageMarker(d, marker_id, bits * k)
        pad = QUIET_BITS * k
        image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
        textures.append(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
    return textures, (bits + 2 * QUIET_BITS) / bits


class Scene:
    """The room: boxes (min, max corners), markers and discs."""

    def __init__(self, region_min, region_max, boxes, markers: list[Marker], discs: list[Disc] = ()):
        self.floor = np.array([[region_min[0], region_min[1], 0.0], [region_max[0], region_min[1], 0.0], [region_max[0], region_max[1], 0.0], [region_min[0], region_max[1], 0.0]])
        self.boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
        self.markers = list(markers)
        self.discs = list(discs)
        self._textures = {(m.dictionary, m.id): marker_textures(m.dictionary, m.id) for m in self.markers}

    def faces(self):
        """Every box face as (corners, outward normal)."""
        for lo, hi in self.boxes:
            for axis in range(3):
                for at_max in (False, True):
                    normal = np.zeros(3)
                    normal[axis] = 1.0 if at_max else -1.0
                    u, v = [a for a in range(3) if a != axis]
                    c = np.empty((4, 3))
                    c[:, axis] = hi[axis] if at_max else lo[axis]
                    c[:, u] = [lo[u], hi[u], hi[u], lo[u]]
                    c[:, v] = [lo[v], lo[v], hi[v], hi[v]]
                    yield c, normal

    def marker_quad(self, m: Marker) -> tuple[np.ndarray, list[np.ndarray]]:
        """The corners (world) of the marker's image with its quiet zone, ArUco's order, lifted
        1 mm off its surface, and its textures, smallest first."""
        textures, ratio = self._textures[(m.dictionary, m.id)]
        h = m.size * ratio / 2.0
        local = np.array([[-h, h, 0.001], [h, h, 0.001], [h, -h, 0.001], [-h, -h, 0.001]])
        return m.center + local @ m.rotation.T, textures


class RenderedCamera:
    """Renders a scene as one camera with ``calibration`` mounted at ``mounting``."""

    def __init__(self, scene: Scene, calibration: Calibration, mounting: Mounting, degradation: Degradation = Degradation()):
        self.scene, self.calibration, self.mounting, self.degradation = scene, calibration, mounting, degradation
        w, h = calibration.width, calibration.height
        k, dist = calibration.matrix, calibration.distortion
        if np.any(dist != 0):
            # Where each image pixel comes from on an ideal pinhole canvas with the same focal
            # lengths, the canvas grown to hold them all.
            grid = np.stack(np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64)), axis=-1).reshape(-1, 1, 2)
            ideal = cv2.undistortPoints(grid, k, dist).reshape(h, w, 2)
            u = ideal[..., 0] * k[0, 0] + k[0, 2]
            v = ideal[..., 1] * k[1, 1] + k[1, 2]
            ox, oy = max(0.0, -np.floor(u.min())) + 2, max(0.0, -np.floor(v.min())) + 2
            self.canvas_size = (int(np.ceil(u.max() + ox)) + 2, int(np.ceil(v.max() + oy)) + 2)
            self.maps = ((u + ox).astype(np.float32), (v + oy).astype(np.float32))
        else:
            ox = oy = 0.0
            self.canvas_size = (w, h)
            self.maps = None
        self.k_canvas = k.copy()
        self.k_canvas[0, 2] += ox
        self.k_canvas[1, 2] += oy

    def render(self, pose, rng: np.random.Generator | None = None) -> np.ndarray:
        """The BGR image from ``pose`` (x, y, z, heading); ``rng`` draws the noise and the
        exposure (without one the image is noiseless, at the nominal exposure)."""
        r, t = world_to_camera(pose, self.mounting)
        cam = -r.T @ t
        w, h = self.canvas_size
        canvas = np.empty((h, w, 3), np.uint8)
        canvas[:] = SKY
        self._polygon(canvas, r, t, self.scene.floor, FLOOR)
        items = []
        for corners, normal in self.scene.faces():
            centre = corners.mean(axis=0)
            if normal @ (cam - centre) > 0:
                shade = 0.55 + 0.45 * abs(float(normal @ LIGHT))
                items.append((np.linalg.norm(centre - cam), 0, corners, tuple(float(c) for c in BOX * shade)))
        for m in self.scene.markers:
            if m.rotation[:, 2] @ (cam - m.center) > 0:
                items.append((np.linalg.norm(m.center - cam) - 1e-3, 1, m, None))
        for d in self.scene.discs:
            angles = np.linspace(0, 2 * np.pi, 48, endpoint=False)
            ring = d.center + np.stack([np.cos(angles), np.sin(angles), np.full_like(angles, 0.001)], axis=1) * [d.diameter / 2, d.diameter / 2, 1.0]
            items.append((np.linalg.norm(d.center - cam) - 1e-3, 0, ring, tuple(float(c) for c in d.colour_rgb[::-1])))
        for _, kind, what, colour in sorted(items, key=lambda i: -i[0]):
            if kind == 0:
                self._polygon(canvas, r, t, what, colour)
            else:
                self._marker(canvas, r, t, what)
        image = canvas if self.maps is None else cv2.remap(canvas, *self.maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return self._degrade(image, rng)

    def _project(self, r, t, points: np.ndarray) -> np.ndarray | None:
        """The canvas pixels of a planar polygon's corners (world), clipped at the near plane."""
        pc = points @ r.T + t
        pc = _clip_near(pc)
        if len(pc) < 3:
            return None
        uv = pc[:, :2] / pc[:, 2:3]
        return uv @ self.k_canvas[:2, :2].T + self.k_canvas[:2, 2]

    def _polygon(self, canvas, r, t, points, colour) -> None:
        uv = self._project(r, t, points)
        if uv is not None and np.all(np.abs(uv) < 1e5):
            cv2.fillPoly(canvas, [np.round(uv * 16).astype(np.int32)], colour, cv2.LINE_AA, shift=4)

    def _marker(self, canvas, r, t, m: Marker) -> None:
        corners, textures = self.scene.marker_quad(m)
        pc = corners @ r.T + t
        if np.any(pc[:, 2] <= NEAR):
            return
        uv = (pc[:, :2] / pc[:, 2:3]) @ self.k_canvas[:2, :2].T + self.k_canvas[:2, 2]
        h, w = canvas.shape[:2]
        x0, y0 = np.floor(uv.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(uv.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            return
        side = float(np.max(np.linalg.norm(uv - np.roll(uv, 1, axis=0), axis=1)))
        texture = next((t for t in textures if t.shape[0] >= side), textures[-1])
        n = texture.shape[0]
        # Texture pixel centres at integers: its outer edges at -0.5 and n - 0.5.
        src = np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]], np.float32)
        homography = cv2.getPerspectiveTransform(src, (uv - [x0, y0]).astype(np.float32))
        size = (x1 - x0, y1 - y0)
        warped = cv2.warpPerspective(texture, homography, size, flags=cv2.INTER_LINEAR)
        mask = cv2.warpPerspective(np.ones((n, n), np.float32), homography, size, flags=cv2.INTER_LINEAR)[..., None]
        roi = canvas[y0:y1, x0:x1]
        roi[:] = (roi * (1.0 - mask) + warped * mask + 0.5).astype(np.uint8)

    def _degrade(self, image: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        d = self.degradation
        gain = d.exposure * (1.0 + (d.exposure_sd * rng.standard_normal() if rng is not None else 0.0))
        out = cv2.convertScaleAbs(image, alpha=max(gain, 0.0))
        if d.blur_sd > 0:
            out = cv2.GaussianBlur(out, (0, 0), d.blur_sd)
        if rng is not None and d.noise_sd > 0:
            out = cv2.add(out, self._noise(rng, out.shape), dtype=cv2.CV_8U)
        return out

    def _noise(self, rng: np.random.Generator, shape) -> np.ndarray:
        """A field of Gaussian noise (whole grey levels): a random window of one of a few
        fields drawn once, since drawing a fresh one would take most of a frame's time."""
        h, w = shape[:2]
        if getattr(self, "_noise_bank", None) is None:
            bank_shape = (NOISE_FIELDS, h + NOISE_SHIFT, w + NOISE_SHIFT, *shape[2:])
            self._noise_bank = np.rint(rng.standard_normal(bank_shape, dtype=np.float32) * self.degradation.noise_sd).astype(np.int16)
        k, dy, dx = rng.integers(NOISE_FIELDS), rng.integers(NOISE_SHIFT), rng.integers(NOISE_SHIFT)
        return self._noise_bank[k, dy : dy + h, dx : dx + w]


def _clip_near(pc: np.ndarray) -> np.ndarray:
    """A convex polygon (camera frame) clipped to z >= NEAR (Sutherland–Hodgman, one plane)."""
    if np.all(pc[:, 2] >= NEAR):
        return pc
    out = []
    for a, b in zip(pc, np.roll(pc, -1, axis=0)):
        a_in, b_in = a[2] >= NEAR, b[2] >= NEAR
        if a_in:
            out.append(a)
        if a_in != b_in:
            s = (NEAR - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out) if out else np.empty((0, 3))
