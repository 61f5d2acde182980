"""Coordinate frames of perception, in one place (the core's are in ``frames.rs``).

- **World** (the paper's): x, y on the floor, z up; the heading is measured from +x towards +y.
  The vehicle is taken level, as in the paper's model: its pose is (x, y, z, heading).
- **Body**: forward, left, up (as the core's).
- **Camera** (OpenCV's): x right, y down in the image, z along the optical axis.
- **Marker** (OpenCV ArUco's, for ``SOLVEPNP_IPPE_SQUARE``): the origin at the marker's centre,
  x to the marker's right, y up the marker, z out of its face towards whoever reads it; the
  corners top-left, top-right, bottom-right, bottom-left.

A camera is mounted at ``position`` on the body; the front camera's optical axis is the body's
forward axis turned ``yaw_deg`` to the left and ``pitch_deg`` down, the downward camera's is
straight down turned ``pitch_deg`` forward and ``yaw_deg`` left, its image's top edge ahead.
A tag on an obstacle face faces out of the face, upright; the target marker lies face up, its
top edge towards +y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The camera axes (x right, y down, z optical) in body axes before the mounting's turns.
_FRONT = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # columns: x, y, z
_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def rot_z(angle: float) -> np.ndarray:
    """A turn by ``angle`` (rad) about z, counter-clockwise seen from above."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class Mounting:
    """Where a camera sits on the body: ``rotation`` turns camera vectors into body vectors."""

    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def front(cls, position=(0.0, 0.0, 0.0), yaw_deg: float = 0.0, pitch_deg: float = 0.0) -> "Mounting":
        # Pitching down turns the forward axis towards -z: a positive turn about the left axis.
        r = rot_z(math.radians(yaw_deg)) @ rot_y(math.radians(pitch_deg)) @ _FRONT
        return cls(np.asarray(position, float), r)

    @classmethod
    def down(cls, position=(0.0, 0.0, 0.0), yaw_deg: float = 0.0, pitch_deg: float = 0.0) -> "Mounting":
        r = rot_z(math.radians(yaw_deg)) @ rot_y(-math.radians(pitch_deg)) @ _DOWN
        return cls(np.asarray(position, float), r)


def body_to_world(pose) -> tuple[np.ndarray, np.ndarray]:
    """The rotation and translation taking body points of a vehicle at ``pose`` (x, y, z,
    heading) to the world."""
    x, y, z, heading = pose
    return rot_z(heading), np.array([x, y, z], float)


def camera_to_world(pose, mounting: Mounting) -> tuple[np.ndarray, np.ndarray]:
    """The rotation and translation taking camera points to the world."""
    r_wb, t_wb = body_to_world(pose)
    return r_wb @ mounting.rotation, t_wb + r_wb @ mounting.position


def world_to_camera(pose, mounting: Mounting) -> tuple[np.ndarray, np.ndarray]:
    """The rotation and translation taking world points to the camera: p_c = R p_w + t."""
    r, t = camera_to_world(pose, mounting)
    return r.T, -r.T @ t


def pose_of_camera(r_wc: np.ndarray, t_wc: np.ndarray, mounting: Mounting) -> tuple[np.ndarray, float]:
    """The vehicle's position and heading from the camera's pose in the world. The heading is
    that of the body's forward axis projected on the floor, so a vehicle tilted by a few degrees
    still gets its heading."""
    r_wb = r_wc @ mounting.rotation.T
    position = t_wc - r_wb @ mounting.position
    return position, math.atan2(r_wb[1, 0], r_wb[0, 0])


def face_marker_rotation(normal) -> np.ndarray:
    """Marker axes (columns x, y, z) in the world for an upright marker on a vertical face whose
    outward normal is ``normal``."""
    z = np.asarray(normal, float)
    y = np.array([0.0, 0.0, 1.0])
    return np.column_stack([np.cross(y, z), y, z])


FLOOR_MARKER_ROTATION = np.eye(3)
"""Marker axes in the world for a marker lying face up, its top edge towards +y."""


def marker_corners(size: float) -> np.ndarray:
    """The corners of a marker of side ``size`` in its own frame, in ArUco's order."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def wrap_angle(a: float) -> float:
    """``a`` in (−π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)
