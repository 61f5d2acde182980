"""The cameras a mission flies with: :class:`RenderedCameras` renders both cameras from the
simulator's true pose (``sensors.camera = "rendered"``), :class:`LiveCameras` reads a real
vehicle's from image sources. Both are what the core's ``WithCamera`` driver calls at the
faster camera's rate: ``frame(time, truth, readings)`` returns the tag fix and the target's image
cell the latest frames gave (see ``crates/ubnav-py/src/camera.rs``)."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from ubnav.perception.detect import PoseFix, TargetDetection
from ubnav.perception.render import Degradation, RenderedCamera
from ubnav.perception.scenario import ScenarioPerception

Seen = tuple[tuple[int, tuple[float, float, float], tuple[float, float, float]] | None, tuple[int, int] | None]


@dataclass
class Reading:
    """What one frame gave: the camera, the mission time, the measured heading and the pose it
    was read with, and the markers, the fix or the target."""

    camera: str
    time: float
    heading: float | None = None
    pose: tuple | None = None
    fix: PoseFix | None = None
    target: TargetDetection | None = None
    tags: list[int] = field(default_factory=list)


def _seen(fix: PoseFix | None, target: TargetDetection | None) -> Seen:
    tag = (fix.tag, tuple(float(v) for v in fix.position), (float(fix.heading), float(fix.position_sd), float(fix.heading_sd))) if fix is not None else None
    cell = tuple(target.cell) if target is not None and target.cell is not None else None
    return tag, cell


class RenderedCameras:
    """Both cameras of ``perception`` rendered in the simulator's room with the target at
    ``target``; ``seed`` draws the image noise. ``keep_frames`` keeps every image with its time
    (for a replay); ``readings`` keeps what each frame gave."""

    def __init__(self, perception: ScenarioPerception, target, seed: int = 0, keep_frames: bool = False):
        self.perception = perception
        r = perception.doc["perception"]["render"]
        degradation = Degradation(r["noise_sd"], r["blur_sd"], r["exposure"], r["exposure_sd"])
        scene = perception.scene(target)
        self.cameras = {c.name: (c, RenderedCamera(scene, c.calibration, c.mounting, degradation)) for c in (perception.front, perception.down)}
        self.rate = max(perception.front.rate, perception.down.rate)
        self.next_due = {name: 0.0 for name in self.cameras}
        self.rng = np.random.default_rng(seed)
        self.frames: list[tuple[str, float, np.ndarray]] | None = [] if keep_frames else None
        self.readings: list[Reading] = []

    def frame(self, time: float, truth, readings: dict) -> Seen:
        fix = target = None
        for name, (model, camera) in self.cameras.items():
            if time + 1e-9 < self.next_due[name]:
                continue
            self.next_due[name] += 1.0 / model.rate
            image = camera.render(truth, self.rng)
            if self.frames is not None:
                self.frames.append((name, time, image))
            reading = read(self.perception, name, image, time, readings.get("heading"), truth)
            self.readings.append(reading)
            fix, target = fix or reading.fix, target or reading.target
        return _seen(fix, target)


def read(perception: ScenarioPerception, camera: str, image: np.ndarray, time: float, heading: float | None, pose=None) -> Reading:
    """What ``camera``'s ``image`` tells: the nearest tag's fix (the measured ``heading``
    helping, see :func:`~ubnav.perception.detect.pose_fix`) or the target (its world position
    from ``pose`` when known)."""
    if camera == "front":
        detections, fixes = perception.read_front(image, heading)
        return Reading(camera, time, heading, pose, fix=fixes[0] if fixes else None, tags=[d.id for d in detections])
    return Reading(camera, time, heading, pose, target=perception.read_down(image, pose))


class LiveCameras:
    """A real vehicle's cameras: each source (see :mod:`ubnav.perception.sources`) is read and
    detected in its own thread as fast as it delivers, and ``frame`` hands the runtime the
    newest fix and target not yet handed, so a slow camera never holds up the 100 Hz loop."""

    def __init__(self, perception: ScenarioPerception, front=None, down=None, rate: float | None = None):
        self.perception = perception
        self.sources = {name: s for name, s in (("front", front), ("down", down)) if s is not None}
        if not self.sources:
            raise ValueError("LiveCameras needs a front or a down camera source")
        self.rate = rate or max(perception.front.rate if front is not None else 0.0, perception.down.rate if down is not None else 0.0)
        self.heading: float | None = None
        self.lock = threading.Lock()
        self.pending: dict[str, Reading] = {}
        self.readings: list[Reading] = []
        self.errors: list[str] = []
        self.stop = threading.Event()
        self.threads = [threading.Thread(target=self._run, args=(name, s), daemon=True, name=f"ubnav-camera-{name}") for name, s in self.sources.items()]
        for t in self.threads:
            t.start()

    def _run(self, name: str, source) -> None:
        try:
            for time, image in source:
                if self.stop.is_set():
                    return
                reading = read(self.perception, name, image, time, self.heading)
                with self.lock:
                    self.readings.append(reading)
                    if reading.fix is not None or reading.target is not None:
                        self.pending[name] = reading
        except Exception as e:  # noqa: BLE001 - reported with the record, the flight goes on
            with self.lock:
                self.errors.append(f"{name} camera: {e}")

    def frame(self, time: float, truth, readings: dict) -> Seen:
        self.heading = readings.get("heading")
        with self.lock:
            front, down = self.pending.pop("front", None), self.pending.pop("down", None)
        return _seen(front.fix if front else None, down.target if down else None)

    def close(self) -> None:
        self.stop.set()
        for s in self.sources.values():
            getattr(s, "close", lambda: None)()
        for t in self.threads:
            t.join(timeout=2.0)
