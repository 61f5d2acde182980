"""A scenario's perception: its tags' poses in the world, its two cameras (calibration, mounting,
rate), the target's look, and what each camera's image tells: the tag fixes of the front camera
and the target's image cell and position in the downward camera's."""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ubnav._core import Scenario, UavModel
from ubnav.perception.calibration import Calibration, fov_warnings, load_calibration
from ubnav.perception.detect import FixUncertainty, MarkerDetection, PoseFix, TagDetector, TargetDetection, colour_blob, normalised, pose_fix
from ubnav.perception.frames import FLOOR_MARKER_ROTATION, Mounting, camera_to_world, face_marker_rotation, world_to_camera

FACE_NORMALS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0)}


@dataclass(frozen=True)
class TagPose:
    id: int
    dictionary: str
    size: float
    center: np.ndarray
    rotation: np.ndarray


@dataclass
class CameraModel:
    """One camera of the scenario: ``name`` is "front" or "down"."""

    name: str
    calibration: Calibration
    mounting: Mounting
    rate: float

    def world_rotation(self, heading: float) -> np.ndarray:
        """World vectors in this camera's frame for a level vehicle with ``heading``."""
        return world_to_camera((0.0, 0.0, 0.0, heading), self.mounting)[0]


class ScenarioPerception:
    """What ``ubnav.perception`` needs of ``scenario``. A calibration file that disagrees with
    the planner's fields of view gives a warning (``warnings`` holds them too)."""

    def __init__(self, scenario: Scenario):
        doc = json.loads(scenario.to_json())
        self.doc = doc
        p = doc["perception"]
        self.model = UavModel(scenario)
        self.dictionary = p["dictionary"]
        self.tags: dict[int, TagPose] = {}
        for obstacle in doc["obstacles"]:
            for tag in obstacle.get("tags", []):
                center = np.array(self.model.tag_center(tag["id"]))
                self.tags[tag["id"]] = TagPose(tag["id"], tag.get("dictionary", self.dictionary), tag.get("size", p["tag_size"]), center, face_marker_rotation(FACE_NORMALS[tag["face"]]))
        self.target = p["target"]
        front_fov = doc["observation"]["front_camera"]
        down = doc["observation"]["down_camera"]
        self.range = front_fov["range"]
        self.max_incidence = math.radians(front_fov["max_incidence_deg"])
        self.warnings: list[str] = []
        front_tan = (math.tan(math.radians(front_fov["horizontal_fov_deg"]) / 2), math.tan(math.radians(front_fov["vertical_fov_deg"]) / 2))
        down_tan = (down["alpha_w"] / 2, down["alpha_h"] / 2)
        self.front = self._camera("front", p["front_camera"], front_tan, ("observation.front_camera.horizontal_fov_deg", "observation.front_camera.vertical_fov_deg"))
        self.down = self._camera("down", p["down_camera"], down_tan, ("the footprint width alpha_w", "the footprint height alpha_h"))
        sd = doc["observation"]["tag_sd"]
        self.uncertainty = FixUncertainty(math.hypot(sd[0], sd[1]) / math.sqrt(2), math.radians(p["fix_heading_sd_deg"]), self.range, self.max_incidence)
        self.detectors: dict[str, TagDetector] = {}
        for tag in self.tags.values():
            d = self.detectors.setdefault(tag.dictionary, TagDetector(self.front.calibration, tag.dictionary))
            d.sizes[tag.id] = tag.size
        target_sizes = {self.target["marker_id"]: self.target["size"]} if self.target["kind"] == "marker" else {}
        self.target_detector = TagDetector(self.down.calibration, self.dictionary, sizes=target_sizes)

    def _camera(self, name: str, setup: dict, tan_half: tuple[float, float], names: tuple[str, str]) -> CameraModel:
        width, height = setup["resolution"]
        if setup["calibration"]:
            calibration = load_calibration(setup["calibration"])
            if (calibration.width, calibration.height) != (width, height):
                if abs(calibration.width / calibration.height - width / height) > 1e-3:
                    raise ValueError(f"{setup['calibration']}: the calibration is for {calibration.width} × {calibration.height} images, perception.{name}_camera.resolution is {width} × {height}, another aspect ratio")
                calibration = calibration.scaled_to(width, height)
            for w in fov_warnings(calibration, tan_half, names):
                message = f"{setup['calibration']} ({name} camera): {w}"
                self.warnings.append(message)
                warnings.warn(message, stacklevel=3)
        else:
            calibration = Calibration.ideal(width, height, *tan_half)
        mount = Mounting.front if name == "front" else Mounting.down
        return CameraModel(name, calibration, mount(setup["position"], setup["yaw_deg"], setup["pitch_deg"]), setup["rate"])

    def read_front(self, image: np.ndarray, heading: float | None = None) -> tuple[list[MarkerDetection], list[PoseFix]]:
        """The markers in a front image and the pose fixes of the scenario's tags among them,
        nearest first; with the measured ``heading`` (rad) the fixes' positions use it (see
        :func:`pose_fix`). Only tags within the front camera's range and incidence fix the
        pose, as the planner's model has it."""
        rotation = self.front.world_rotation(heading) if heading is not None else None
        expected = (lambda i: rotation @ self.tags[i].rotation[:, 2] if i in self.tags else None) if rotation is not None else None
        detections: list[MarkerDetection] = []
        for detector in self.detectors.values():
            detections += detector.detect(image, expected)
        fixes = []
        for d in detections:
            tag = self.tags.get(d.id)
            if tag is None or d.position is None or tag.dictionary not in self.detectors:
                continue
            fix = pose_fix(d, tag.rotation, tag.center, self.front.mounting, self.uncertainty, heading)
            if fix.distance <= self.range and fix.viewing_angle <= self.max_incidence:
                fixes.append(fix)
        return detections, sorted(fixes, key=lambda f: f.distance)

    def read_down(self, image: np.ndarray, pose=None) -> TargetDetection | None:
        """The target in a downward image: its image cell and, from the vehicle's ``pose``
        (x, y, z, heading) when known, its world position."""
        t = self.target
        marker = None
        if t["kind"] == "marker":
            up = self.down.world_rotation(pose[3]) @ np.array([0.0, 0.0, 1.0]) if pose is not None else None
            found = [d for d in self.target_detector.detect(image, (lambda _: up) if up is not None else None) if d.id == t["marker_id"]]
            if not found:
                return None
            marker = found[0]
            pixel = _diagonal_crossing(marker.corners)
        else:
            pixel = colour_blob(image, t["colour"], t["colour_tolerance"])
            if pixel is None:
                return None
        x, y = normalised(self.down.calibration, pixel)
        cell = self.model.image_cell_of_angles((math.atan(x), math.atan(y)))
        world = None
        if pose is not None:
            r_wc, t_wc = camera_to_world(pose, self.down.mounting)
            if marker is not None:
                world = r_wc @ marker.position + t_wc
            else:
                ray = r_wc @ np.array([x, y, 1.0])
                plane = self.model.target_mean[2]
                if ray[2] < 0:
                    world = t_wc + ray * (plane - t_wc[2]) / ray[2]
        return TargetDetection(np.asarray(pixel, float), cell, world, marker)

    def scene(self, target) -> "Scene":
        """The scenario's room for the renderer, the target at ``target``."""
        from ubnav.perception.render import Disc, Marker, Scene

        markers = [Marker(tag.dictionary, tag.id, tag.center, tag.rotation, tag.size) for tag in self.tags.values()]
        discs = []
        centre = np.asarray(target, float)
        if self.target["kind"] == "marker":
            markers.append(Marker(self.dictionary, self.target["marker_id"], centre, FLOOR_MARKER_ROTATION, self.target["size"]))
        else:
            discs.append(Disc(centre, self.target["size"], tuple(self.target["colour"])))
        region = self.doc["region"]
        boxes = [(o["min"], o["max"]) for o in self.doc["obstacles"]]
        return Scene(region["min"], region["max"], boxes, markers, discs)


def _diagonal_crossing(corners: np.ndarray) -> np.ndarray:
    """Where a quadrilateral's diagonals cross: its centre's image under perspective."""
    p0, p1, p2, p3 = corners
    a, b = p2 - p0, p3 - p1
    cross = lambda u, v: u[0] * v[1] - u[1] * v[0]  # noqa: E731
    return p0 + cross(p1 - p0, b) / cross(a, b) * a
