"""What a report is made from: the scenario's geometry, mission records and evaluation directories.

Everything here is plain data (numpy arrays, dataclasses); the figures, the animation and the
HTML page only read it. Every problem with the input raises :class:`ReportError` with a message
that names the file and what is wrong with it.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ubnav._core import Error, Scenario, ScenarioError, UavModel, UavState, geodesic_route
from ubnav.files import read_json
from ubnav import outcomes
from ubnav.logs.record import check_mission_record
from ubnav.scenarios import load_scenario

RUN_KEY = re.compile(r"^(?P<solver>.+)-target(?P<target>\d+)-run(?P<run>\d+)$")


class ReportError(Error, ValueError):
    """The input of a report is missing, unreadable or not a mission or evaluation."""


# --------------------------------------------------------------------------- scene geometry


@dataclass(frozen=True)
class Tag:
    id: int
    face: str  # "+x", "-x", "+y", "-y": the outward normal of the face carrying it
    center: tuple[float, float, float]

    @property
    def normal(self) -> tuple[float, float]:
        sign = 1.0 if self.face[0] == "+" else -1.0
        return (sign, 0.0) if self.face[1] == "x" else (0.0, sign)


@dataclass(frozen=True)
class Obstacle:
    name: str
    min: tuple[float, float, float]
    max: tuple[float, float, float]
    tags: tuple[Tag, ...]

    @property
    def height(self) -> float:
        return self.max[2] - self.min[2]


@dataclass
class Scene:
    """The scenario's geometry, as the figures draw it, and its model for camera geometry."""

    scenario: Scenario
    name: str
    region_min: tuple[float, float, float]
    region_max: tuple[float, float, float]
    obstacles: list[Obstacle]
    start: tuple[float, float, float]
    target_locations: list[tuple[float, float, float]]
    collision_radius: float
    _models: dict = field(default_factory=dict, repr=False)
    _routes: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, scenario: Scenario, world: dict | None = None) -> Scene:
        """The scene of ``scenario``, or of ``world``: its JSON as environment changes left it."""
        d = world if world is not None else json.loads(scenario.to_json())
        obstacles = [
            Obstacle(o["name"], tuple(o["min"]), tuple(o["max"]), tuple(Tag(t["id"], t["face"], tuple(t["center"]) if t.get("center") else _face_center(o, t["face"])) for t in o.get("tags", [])))
            for o in d.get("obstacles", [])
        ]
        return cls(
            scenario=scenario,
            name=d["scenario"]["name"],
            region_min=tuple(d["region"]["min"]),
            region_max=tuple(d["region"]["max"]),
            obstacles=obstacles,
            start=tuple(d["uav"]["start"]),
            target_locations=[tuple(t) for t in d["target"]["locations"]],
            collision_radius=d["uav"]["collision_radius"],
        )

    def is_tall(self, o: Obstacle) -> bool:
        """Reaches the ceiling (cannot be flown over)."""
        return o.max[2] >= self.region_max[2] - 1e-6

    @property
    def tags(self) -> list[Tag]:
        return [t for o in self.obstacles for t in o.tags]

    def model(self, target) -> UavModel:
        key = tuple(float(v) for v in target)
        if key not in self._models:
            self._models[key] = UavModel(self.scenario, key)
        return self._models[key]

    def route(self, target) -> np.ndarray:
        """The geodesic route of the planner's sphere from the start to ``target`` (points × 3;
        empty when none leads there, or ``target`` is not a valid target location)."""
        key = tuple(float(v) for v in target)
        if key not in self._routes:
            try:
                found = geodesic_route(self.scenario, key)
            except ScenarioError:
                found = None
            self._routes[key] = np.asarray(found["points"], dtype=float) if found else np.zeros((0, 3))
        return self._routes[key]

    def footprint(self, pose, target) -> np.ndarray:
        """The downward camera's footprint on the floor from ``pose`` (x, y, z, heading): 4×2 corners."""
        state = UavState(tuple(float(v) for v in pose[:3]), float(pose[3]), tuple(float(v) for v in target))
        return np.asarray(self.model(target).footprint(state)["corners"], dtype=float)

    def visible_tag(self, pose, target) -> int | None:
        state = UavState(tuple(float(v) for v in pose[:3]), float(pose[3]), tuple(float(v) for v in target))
        return self.model(target).visible_tag(state)


def _face_center(o: dict, face: str) -> tuple[float, float, float]:
    lo, hi = o["min"], o["max"]
    c = [(a + b) / 2 for a, b in zip(lo, hi)]
    axis = 0 if face[1] == "x" else 1
    c[axis] = hi[axis] if face[0] == "+" else lo[axis]
    return tuple(c)


# --------------------------------------------------------------------------- one mission


@dataclass
class Mission:
    """One mission record (``mission.json``) with the arrays the figures need."""

    record: dict
    path: Path
    scene: Scene

    @property
    def solver(self) -> str:
        return self.record["solver"]

    @property
    def target(self) -> tuple[float, float, float]:
        """The true target; a real flight knows only where the camera put it, or the prior's mean."""
        r = self.record
        return tuple(r["target"] or r.get("detected_target_position") or r["target_belief_mean"])

    @property
    def outcome(self) -> str:
        return self.record["outcome"]

    @property
    def records(self) -> list[dict]:
        return self.record["records"]

    @cached_property
    def hover_offset(self) -> float:
        """Trajectory time at which the mission (flight time 0) started: the end of the hover."""
        t = self.record["trajectory"]["time"]
        return (t[-1] - self.record["flight_time"]) if t else 0.0

    @cached_property
    def t(self) -> np.ndarray:
        """Flight time of each 10 Hz trajectory sample (negative during the hover)."""
        return np.asarray(self.record["trajectory"]["time"], dtype=float) - self.hover_offset

    @cached_property
    def true(self) -> np.ndarray:
        """The true path; a real flight has none, and its figures draw the on-board estimate."""
        tr = self.record["trajectory"]
        return _poses(tr["true_pose"] or tr["estimated_pose"])

    @cached_property
    def est(self) -> np.ndarray:
        return _poses(self.record["trajectory"]["estimated_pose"])

    @cached_property
    def flight(self) -> np.ndarray:
        """Indices of the samples from the end of the hover on (the path that was planned)."""
        idx = np.nonzero(self.t >= -0.05)[0]
        return idx if len(idx) else np.arange(len(self.t))

    @cached_property
    def visible_tags(self) -> list[int | None]:
        """The tag the front camera reads from the true pose at each sample (the observation
        module's fixes come from these readings)."""
        return [self.scene.visible_tag(p, self.target) for p in self.true]

    @cached_property
    def tag_samples(self) -> np.ndarray:
        return np.asarray([i for i, v in enumerate(self.visible_tags) if v is not None], dtype=int)

    @property
    def end_pose(self) -> np.ndarray:
        if len(self.true):
            return self.true[-1]
        last = self.records[-1] if self.records else None
        return np.asarray(last["true_pose"] if last and last.get("true_pose") else [*self.record["start"], math.pi / 2])

    def pose_at(self, flight_time: float, which: str = "true") -> np.ndarray:
        """The pose at ``flight_time`` (nearest trajectory sample; the start pose when empty)."""
        arr = self.true if which == "true" else self.est
        if not len(arr):
            return np.asarray([*self.record["start"], math.pi / 2])
        i = int(np.argmin(np.abs(self.t - flight_time)))
        return arr[i]

    def step_pose(self, k: int, which: str = "true") -> np.ndarray:
        """The pose when action ``k`` started (``k == steps``: the final pose)."""
        if k >= len(self.records):
            return self.end_pose if which == "true" else (self.est[-1] if len(self.est) else self.end_pose)
        return self.pose_at(self.records[k]["time"], which)

    def belief(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """UAV and target particle positions (n×3 each) of record ``k``: the belief when action k started."""
        b = self.records[k]["belief"]
        return _points(b.get("uav", [])), _points(b.get("target", []))

    def belief_spread(self, k: int) -> float:
        """Horizontal spread of the UAV particles: sqrt(var x + var y), in metres."""
        uav, _ = self.belief(k)
        return float(np.sqrt(uav[:, 0].var() + uav[:, 1].var())) if len(uav) > 1 else 0.0

    @cached_property
    def tag_steps(self) -> list[int]:
        """Records whose belief followed an observation that read a tag."""
        out = []
        for k in range(1, len(self.records)):
            obs = self.records[k - 1].get("observation") or {}
            if obs.get("tag") is not None:
                out.append(k)
        return out

    def chosen_steps(self) -> list[tuple[int, str]]:
        """The steps of the belief figure (paper Figure 5): start, midway, tag sighting, end."""
        n = len(self.records)
        if n == 0:
            return []
        tag = None
        if self.tag_steps:
            tag = self.tag_steps[0]
        elif len(self.tag_samples):
            t_seen = self.t[self.tag_samples[0]]
            later = [k for k, r in enumerate(self.records) if r["time"] >= t_seen]
            tag = later[0] if later else None
        last = n - 1
        mid = (tag // 2 if tag and tag >= 2 else n // 2) if n > 2 else None
        end_label = outcomes.label(self.outcome)
        steps = [(0, "initial belief"), (mid, "after some steps"), (tag, "AR tag read"), (last, f"last action ({end_label} at its end)")]
        seen, out = set(), []
        for k, label in steps:
            if k is None or k in seen or not 0 <= k < n:
                continue
            seen.add(k)
            out.append((k, label))
        return sorted(out)

    @property
    def label(self) -> str:
        x, y, z = self.target
        return f"{self.solver}, target ({x:g}, {y:g}, {z:g})"


def _poses(rows) -> np.ndarray:
    a = np.asarray(rows, dtype=float)
    return a.reshape(-1, 4) if a.size else np.zeros((0, 4))


def _points(rows) -> np.ndarray:
    a = np.asarray(rows, dtype=float)
    return a.reshape(-1, 3) if a.size else np.zeros((0, 3))


def _read_json(path: Path, what: str):
    return read_json(path, what, ReportError)


def read_mission_record(path: Path) -> dict:
    return check_mission_record(_read_json(path, "mission record"), path, ReportError)


# --------------------------------------------------------------------------- evaluations


@dataclass
class Evaluation:
    """An evaluation directory: ``summary.json``, ``runs/*.json`` and the full records of run 0."""

    path: Path
    scene: Scene
    rows: list[dict]
    runs: list[dict]  # per run: solver, target (index), run, outcome, flight_time, ...
    missions: dict[tuple[str, int], Mission]

    @property
    def solvers(self) -> list[str]:
        return list(dict.fromkeys(r["solver"] for r in self.rows))

    @property
    def targets(self) -> list[tuple[float, float, float]]:
        return list(dict.fromkeys(tuple(r["target"]) for r in self.rows))

    def target_index(self, target) -> int:
        return self.targets.index(tuple(target))

    def runs_of(self, solver: str, target_index: int) -> list[dict]:
        return [r for r in self.runs if r["solver"] == solver and r["target"] == target_index]

    @property
    def first_mission(self) -> Mission | None:
        for solver in self.solvers:
            for ti in range(len(self.targets)):
                if (solver, ti) in self.missions:
                    return self.missions[(solver, ti)]
        return None


# --------------------------------------------------------------------------- loading


def scene_for(record_scenario: str | None, scenario: Scenario | str | Path | None, where: Path, flown: str | None = None, warnings: list[str] | None = None) -> Scene:
    """The scene of a record: the scenario as flown (``flown``, the TOML the record keeps) when
    there is one, with a warning in ``warnings`` when a given ``scenario`` differs from it; else
    ``scenario`` when given (checked against the record's name), else the built-in scenario the
    record names (records made before the scenario was kept)."""
    given = _given_scenario(scenario)
    if flown is not None:
        try:
            as_flown = Scenario.from_toml(flown, f"{where} (the scenario as flown)")
        except ScenarioError as e:
            raise ReportError(str(e)) from None
        if given is not None and given.to_toml() != as_flown.to_toml() and warnings is not None:
            warnings.append(
                f"{where}: the scenario given ({given.name}) differs from the one the mission flew, "
                "which the record keeps; the report draws the one flown"
            )
        return Scene.of(as_flown)
    if given is not None:
        if record_scenario is not None and given.name != record_scenario:
            raise ReportError(f"{where}: the mission flew scenario {record_scenario!r}, but the scenario given is {given.name!r}")
        return Scene.of(given)
    if record_scenario is None:
        raise ReportError(f"{where}: no mission record names the scenario; pass --scenario FILE")
    try:
        return Scene.of(load_scenario(record_scenario))
    except ScenarioError:
        raise ReportError(
            f"{where}: the mission flew scenario {record_scenario!r}, which is not a built-in scenario; "
            "pass the scenario file it flew with --scenario FILE"
        ) from None


def _given_scenario(scenario: Scenario | str | Path | None) -> Scenario | None:
    if scenario is None or isinstance(scenario, Scenario):
        return scenario
    try:
        return load_scenario(scenario)
    except ScenarioError as e:
        raise ReportError(str(e)) from None


def _flown(record: dict, path: Path) -> str | None:
    """The scenario TOML a record keeps (None in records made before it was kept)."""
    flown = record.get("scenario_toml")
    if flown is not None and not isinstance(flown, str):
        raise ReportError(f"{path}: damaged mission record: scenario_toml: must be the scenario's TOML text")
    return flown


def load_mission(path: Path, scenario=None, warnings: list[str] | None = None) -> Mission:
    record = read_mission_record(path)
    return Mission(record, path, scene_for(record["scenario"], scenario, path, _flown(record, path), warnings))


def load_evaluation(path: Path, scenario=None, warnings: list[str] | None = None) -> Evaluation:
    summary_path = path / "summary.json"
    rows = _read_json(summary_path, "evaluation summary")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) and {"solver", "target", "runs", "success_rate"} <= r.keys() for r in rows):
        raise ReportError(f"{summary_path}: not an evaluation summary (expected a non-empty list of rows with solver, target, runs, success_rate)")
    runs_dir = path / "runs"
    if not runs_dir.is_dir():
        raise ReportError(f"{path}: an evaluation directory needs runs/ beside summary.json")
    targets = list(dict.fromkeys(tuple(r["target"]) for r in rows))
    runs, records = [], {}
    for p in sorted(runs_dir.glob("*.json")):
        if p.name.endswith(".mission.json"):
            m = RUN_KEY.match(p.name.removesuffix(".mission.json"))
            if m:
                records[(m["solver"], int(m["target"]))] = (p, read_mission_record(p))
            continue
        m = RUN_KEY.match(p.stem)
        if not m:
            continue
        r = _read_json(p, "run summary")
        if not isinstance(r, dict) or "outcome" not in r:
            raise ReportError(f"{p}: not a run summary (no 'outcome')")
        runs.append(r | {"solver": m["solver"], "target": int(m["target"]), "run": int(m["run"])})
    if not runs:
        raise ReportError(f"{runs_dir}: no run summaries (files SOLVER-targetN-runNNN.json)")
    names = {rec["scenario"] for _, rec in records.values()}
    if len(names) > 1:
        raise ReportError(f"{runs_dir}: the mission records name different scenarios: {', '.join(sorted(names))}")
    flown = _evaluation_scenario(path, records)
    scene = scene_for(next(iter(names)) if names else None, scenario, runs_dir, flown, warnings)
    # Only what summary.json covers (a directory reused with other solvers or targets keeps
    # older files): its (solver, target) pairs, its run counts, records with its targets.
    # An interrupted evaluation's rows count the runs finished, which need not be the first.
    wanted = {(r["solver"], targets.index(tuple(r["target"]))): r["runs"] for r in rows}
    runs = _first_runs(runs, wanted)
    if not runs:
        raise ReportError(f"{runs_dir}: none of the run summaries belongs to the solvers and targets of summary.json")
    missions = {}
    for key, (p, rec) in records.items():
        if key in wanted and all(abs(a - b) < 1e-9 for a, b in zip(targets[key[1]], rec["target"])):
            missions[key] = Mission(rec, p, scene)
    return Evaluation(path, scene, rows, runs, missions)


def _evaluation_scenario(path: Path, records: dict) -> str | None:
    """The scenario an evaluation flew: its settings.json keeps it, as do its full records."""
    settings = path / "settings.json"
    if settings.exists():
        stored = _read_json(settings, "evaluation settings")
        if isinstance(stored, dict) and isinstance(stored.get("scenario"), str):
            return stored["scenario"]
    for p, record in records.values():
        flown = _flown(record, p)
        if flown is not None:
            return flown
    return None


def _first_runs(runs: list[dict], wanted: dict) -> list[dict]:
    """Per (solver, target), the ``wanted`` runs of lowest run number."""
    kept, counts = [], {}
    for r in sorted(runs, key=lambda r: r["run"]):
        key = (r["solver"], r["target"])
        if counts.get(key, 0) < wanted.get(key, 0):
            counts[key] = counts.get(key, 0) + 1
            kept.append(r)
    return kept


def load(source: str | Path, scenario=None, warnings: list[str] | None = None) -> Mission | Evaluation:
    """A mission (a ``mission.json`` or a directory holding one) or an evaluation directory
    (``summary.json`` and ``runs/``). What the report should tell its reader (a ``scenario``
    that differs from the one flown) is appended to ``warnings``."""
    path = Path(source)
    if not path.exists():
        raise ReportError(f"{path}: no such file or directory")
    if path.is_file():
        return load_mission(path, scenario, warnings)
    if (path / "summary.json").exists():
        return load_evaluation(path, scenario, warnings)
    if (path / "mission.json").exists():
        return load_mission(path / "mission.json", scenario, warnings)
    contents = sorted(p.name for p in path.iterdir())
    shown = ", ".join(contents[:6]) + (", …" if len(contents) > 6 else "")
    raise ReportError(
        f"{path}: neither a mission (no mission.json) nor an evaluation (no summary.json)"
        + (f"; it holds {shown}" if contents else "; the directory is empty")
    )
