"""Reading AR tags and the target from images with OpenCV's ArUco module.

:class:`TagDetector` finds markers with sub-pixel corners and their poses in the camera frame by
``solvePnP`` (``SOLVEPNP_IPPE_SQUARE``). A planar square seen nearly head-on has two poses that
fit its corners almost equally well (the tilt's sign is ambiguous); when the direction of the
marker's normal in the camera is known roughly (the vehicle flies level, as in the paper's model,
and its IMU measures the heading), the detector takes the solution closer to it.

Seen head-on, a small marker's rotation is the least certain part of its pose (a turn of a degree
moves its corners by less than a tenth of a pixel), and the camera position derived from it
inherits that error times the distance. :func:`pose_fix` therefore places the camera from the
marker's position (its bearing and its apparent size, both first-order precise) turned by the
measured heading when one is given, and reports the tag's own heading beside it.
:func:`pose_fix` turns a tag's pose and its known pose in the world into the vehicle's position
and heading, with standard deviations that grow with distance and viewing angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ubnav.perception.calibration import Calibration
from ubnav.perception.frames import Mounting, marker_corners, pose_of_camera, rot_z


def aruco_dictionary(name: str):
    """OpenCV's predefined dictionary ``name`` (``DICT_4X4_50``, …)."""
    code = getattr(cv2.aruco, name, None)
    if not name.startswith("DICT_") or not isinstance(code, int):
        raise ValueError(f"`{name}` is not an ArUco dictionary")
    return cv2.aruco.getPredefinedDictionary(code)


@dataclass
class MarkerDetection:
    """One marker: its id, corners (4 × [u, v] pixels, ArUco's order), and, with a size, its
    centre (m) and rotation (marker to camera) in the OpenCV camera frame."""

    id: int
    corners: np.ndarray
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None

    def distance(self) -> float:
        return float(np.linalg.norm(self.position))

    def viewing_angle(self) -> float:
        """The angle (rad) between the marker's normal and the line of sight to it."""
        normal = self.rotation[:, 2]
        return math.acos(min(1.0, float(-normal @ self.position) / self.distance()))

    def as_json(self) -> dict:
        out = {"id": self.id, "corners": self.corners.round(3).tolist()}
        if self.position is not None:
            out["position"] = [round(float(v), 5) for v in self.position]
            out["rotation"] = self.rotation.round(6).tolist()
        return out


def _refine_parameters() -> "cv2.aruco.DetectorParameters":
    p = cv2.aruco.DetectorParameters()
    # Two adaptive thresholds (windows of 5 and 15 pixels) instead of OpenCV's three (3, 13,
    # 23): each costs a pass over the image and its contours, and on the rendered frames the
    # two find the same markers with the same corners, under blur and noise as well.
    p.adaptiveThreshWinSizeMin = 5
    p.adaptiveThreshWinSizeMax = 15
    p.adaptiveThreshWinSizeStep = 10
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    p.cornerRefinementWinSize = 4
    p.cornerRefinementMaxIterations = 50
    p.cornerRefinementMinAccuracy = 0.01
    return p


class TagDetector:
    """Detects the markers of ``dictionary`` in images of a camera with ``calibration``; a
    marker's side comes from ``sizes`` (id → m) or ``default_size``; without either it has
    corners only."""

    def __init__(self, calibration: Calibration, dictionary: str = "DICT_4X4_50", *, sizes: dict[int, float] | None = None, default_size: float | None = None):
        self.calibration = calibration
        self.detector = cv2.aruco.ArucoDetector(aruco_dictionary(dictionary), _refine_parameters())
        self.sizes = dict(sizes or {})
        self.default_size = default_size

    def detect(self, image: np.ndarray, expected_normal=None) -> list[MarkerDetection]:
        """The markers in ``image`` (grey or BGR), sorted by id. ``expected_normal(id)``: the
        direction (camera frame) marker ``id``'s normal is expected to have, or None, to pick
        between the two poses of a nearly head-on square."""
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        corners, ids, _ = self.detector.detectMarkers(grey)
        if ids is None:
            return []
        out = []
        for c, i in zip(corners, ids.ravel()):
            d = MarkerDetection(int(i), c.reshape(4, 2).astype(float))
            size = self.sizes.get(d.id, self.default_size)
            if size is not None:
                d.rotation, d.position = self.pose(d.corners, size, expected_normal(d.id) if expected_normal else None)
            out.append(d)
        return sorted(out, key=lambda d: d.id)

    def pose(self, corners: np.ndarray, size: float, expected_normal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The marker's rotation (marker to camera) and centre in the camera frame."""
        k, dist = self.calibration.matrix, self.calibration.distortion
        _, rvecs, tvecs, errors = cv2.solvePnPGeneric(marker_corners(size), corners, k, dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        poses = [(cv2.Rodrigues(r)[0], t.ravel()) for r, t in zip(rvecs, tvecs)]
        if expected_normal is not None and len(poses) > 1:
            # Among the solutions that fit the corners within a pixel of the best (the other is
            # the tilt's mirror image), the one whose normal is closest to the expected one.
            best = float(np.min(errors))
            fitting = [p for p, e in zip(poses, np.ravel(errors)) if e <= best + 1.0]
            return max(fitting, key=lambda p: float(p[0][:, 2] @ expected_normal))
        return poses[0]


@dataclass
class PoseFix:
    """The vehicle's pose implied by a tag: world position (m), heading (rad) and their
    standard deviations, with the distance (m) and viewing angle (rad) it was read at."""

    tag: int
    position: np.ndarray
    heading: float
    position_sd: float
    heading_sd: float
    distance: float
    viewing_angle: float

    def as_json(self) -> dict:
        return {
            "tag": self.tag,
            "position": [round(float(v), 4) for v in self.position],
            "heading_deg": round(math.degrees(self.heading), 3),
            "position_sd": round(self.position_sd, 4),
            "heading_sd_deg": round(math.degrees(self.heading_sd), 3),
            "distance": round(self.distance, 4),
            "viewing_angle_deg": round(math.degrees(self.viewing_angle), 2),
        }


@dataclass(frozen=True)
class FixUncertainty:
    """A tag fix's standard deviations read at ``reference_distance`` head-on; both grow with
    the distance (the position with its square, as the depth error of a pinhole does, the
    heading linearly) and with 1 / cos of the viewing angle (the marker's foreshortening)."""

    position_sd: float
    heading_sd: float
    reference_distance: float
    max_viewing_angle: float

    def at(self, distance: float, angle: float) -> tuple[float, float]:
        r = distance / self.reference_distance
        slant = 1.0 / max(math.cos(angle), math.cos(self.max_viewing_angle))
        return self.position_sd * r * r * slant, self.heading_sd * r * slant


def pose_fix(detection: MarkerDetection, marker_rotation: np.ndarray, marker_center: np.ndarray, mounting: Mounting, uncertainty: FixUncertainty, heading: float | None = None) -> PoseFix:
    """The vehicle's pose from a marker seen by a camera with ``mounting``, the marker's axes
    ``marker_rotation`` (columns, world) and centre in the world known. With the measured
    ``heading`` (rad, level flight) the camera's orientation is the heading's, and only the
    marker's position in the image places it; the fix's heading is always the tag's."""
    r_wc = marker_rotation @ detection.rotation.T
    _, tag_heading = pose_of_camera(r_wc, np.zeros(3), mounting)
    if heading is not None:
        r_wc = rot_z(heading) @ mounting.rotation
    t_wc = np.asarray(marker_center, float) - r_wc @ detection.position
    position, _ = pose_of_camera(r_wc, t_wc, mounting)
    heading = tag_heading
    distance, angle = detection.distance(), detection.viewing_angle()
    position_sd, heading_sd = uncertainty.at(distance, angle)
    return PoseFix(detection.id, position, heading, position_sd, heading_sd, distance, angle)


@dataclass
class TargetDetection:
    """The target in the downward image: its pixel, the paper's image cell [column, row], and
    its world position when the vehicle's pose is known."""

    pixel: np.ndarray
    cell: tuple[int, int] | None
    world: np.ndarray | None = None
    marker: MarkerDetection | None = field(default=None, repr=False)

    def as_json(self) -> dict:
        return {
            "pixel": [round(float(v), 2) for v in self.pixel],
            "cell": list(self.cell) if self.cell is not None else None,
            "position": [round(float(v), 4) for v in self.world] if self.world is not None else None,
        }


def colour_blob(image: np.ndarray, colour_rgb, tolerance: float, min_pixels: int = 12) -> np.ndarray | None:
    """The centroid (pixels) of the largest blob of pixels within ``tolerance`` (RGB distance)
    of ``colour_rgb`` in the BGR ``image``, or None."""
    if image.ndim != 3:
        return None
    bgr = np.array(colour_rgb[::-1], np.float32)
    distance = np.linalg.norm(image.astype(np.float32) - bgr, axis=2)
    mask = (distance <= tolerance).astype(np.uint8)
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return centroids[best] if stats[best, cv2.CC_STAT_AREA] >= min_pixels else None


def normalised(calibration: Calibration, pixel) -> np.ndarray:
    """The undistorted normalised image coordinates (x right, y down) of ``pixel``."""
    p = np.asarray(pixel, np.float64).reshape(1, 1, 2)
    return cv2.undistortPoints(p, calibration.matrix, calibration.distortion).reshape(2)
