"""The one check of a loaded mission record (``mission.json``, written by the core's
``MissionRecord``), shared by ``ubnav report`` and ``ubnav export``: a damaged or hand-edited
record is an error naming the field (``records[0].belief: missing``) instead of a ``KeyError``,
``IndexError`` or ``TypeError`` deep inside a figure or the bag writer."""

from __future__ import annotations

import json
import math
from pathlib import Path

# Every key the core writes; the report and the bag read them all.
MISSION_KEYS = (
    "scenario", "solver", "seed", "clock", "start", "target", "target_belief_mean", "action_names", "outcome",
    "flight_time", "flight_start", "discounted_return", "steps", "tag_fixes", "detected_target_position",
    "records", "trajectory", "events", "timing",
)  # fmt: skip


class _Bad(Exception):
    """A field of the record and what is wrong with it."""

    def __init__(self, field: str, problem: str):
        super().__init__(field, problem)
        self.field, self.problem = field, problem


def _show(v) -> str:
    """A value as the JSON it came from (null, "here"), shortened."""
    text = json.dumps(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _get(obj: dict, key: str, field: str):
    if key not in obj:
        raise _Bad(f"{field}.{key}" if field else key, "missing")
    return obj[key]


def is_finite_number(v) -> bool:
    """Whether a parsed JSON value is a finite number (bool is an int in Python, but true is not
    a time)."""
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _number(v, field: str) -> float:
    if not is_finite_number(v):
        raise _Bad(field, f"must be a finite number, got {_show(v)}")
    return v


def _whole(v, field: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise _Bad(field, f"must be a whole number ≥ 0, got {_show(v)}")
    return v


def _typed(kind: type, name: str):
    """The check that a value is a `kind` (`name` in the error)."""

    def check(v, field: str):
        if not isinstance(v, kind):
            raise _Bad(field, f"must be {name}, got {_show(v)}")
        return v

    return check


_text = _typed(str, "a string")
_list = _typed(list, "a list")
_object = _typed(dict, "an object")


def _vector(v, field: str, n: int) -> list:
    if not isinstance(v, list) or len(v) != n:
        raise _Bad(field, f"must be {n} numbers, got {_show(v)}")
    for i, x in enumerate(v):
        _number(x, f"{field}[{i}]")
    return v


def _vectors(v, field: str, n: int) -> list:
    for i, x in enumerate(_list(v, field)):
        _vector(x, f"{field}[{i}]", n)
    return v


def _optional(check, v, field: str, *args):
    return None if v is None else check(v, field, *args)


def _top(r: dict) -> None:
    for key in ("scenario", "solver", "clock", "outcome"):
        _text(r[key], key)
    for key in ("seed", "steps", "tag_fixes"):
        _whole(r[key], key)
    for key in ("flight_time", "flight_start", "discounted_return"):
        _number(r[key], key)
    for key in ("start", "target_belief_mean"):
        _vector(r[key], key, 3)
    for key in ("target", "detected_target_position"):
        _optional(_vector, r[key], key, 3)
    for i, name in enumerate(_list(r["action_names"], "action_names")):
        _text(name, f"action_names[{i}]")
    _whole(_get(_object(r["timing"], "timing"), "takeoff_unix_ns", "timing"), "timing.takeoff_unix_ns")


def _step(s, field: str) -> None:
    s = _object(s, field)
    _whole(_get(s, "index", field), f"{field}.index")
    _number(_get(s, "time", field), f"{field}.time")
    _optional(_whole, _get(s, "action", field), f"{field}.action")
    _text(_get(s, "action_name", field), f"{field}.action_name")
    _optional(_vector, _get(s, "predicted_pose", field), f"{field}.predicted_pose", 4)
    _number(_get(s, "reward", field), f"{field}.reward")
    _optional(_vector, _get(s, "true_pose", field), f"{field}.true_pose", 4)
    _vector(_get(s, "estimated_pose", field), f"{field}.estimated_pose", 4)
    _optional(_object, _get(s, "planner", field), f"{field}.planner")
    b = _object(_get(s, "belief", field), f"{field}.belief")
    _whole(_get(b, "particles", f"{field}.belief"), f"{field}.belief.particles")
    _vectors(_get(b, "uav", f"{field}.belief"), f"{field}.belief.uav", 3)
    _vectors(_get(b, "target", f"{field}.belief"), f"{field}.belief.target", 3)


def _trajectory(t) -> None:
    t = _object(t, "trajectory")
    times = _list(_get(t, "time", "trajectory"), "trajectory.time")
    for i, x in enumerate(times):
        _number(x, f"trajectory.time[{i}]")
    estimated = _vectors(_get(t, "estimated_pose", "trajectory"), "trajectory.estimated_pose", 4)
    true = _vectors(_get(t, "true_pose", "trajectory"), "trajectory.true_pose", 4)
    if len(estimated) != len(times):
        raise _Bad("trajectory.estimated_pose", f"has {len(estimated)} poses for {len(times)} times")
    # A real vehicle's true pose is unknown: none at all, or one per time.
    if true and len(true) != len(times):
        raise _Bad("trajectory.true_pose", f"has {len(true)} poses for {len(times)} times")


def _check(r) -> None:
    steps = _list(r["records"], "records")
    _top(r)
    if len(steps) != r["steps"]:
        raise _Bad("records", f"has {len(steps)} steps but 'steps' is {r['steps']}")
    for i, s in enumerate(steps):
        _step(s, f"records[{i}]")
    _trajectory(r["trajectory"])
    if not r["trajectory"]["time"]:
        raise _Bad("trajectory.time", "is empty: the mission has no flight to show")
    for i, e in enumerate(_list(r["events"], "events")):
        e = _object(e, f"events[{i}]")
        _number(_get(e, "time", f"events[{i}]"), f"events[{i}].time")
        _text(_get(e, "kind", f"events[{i}]"), f"events[{i}].kind")
        _text(_get(e, "detail", f"events[{i}]"), f"events[{i}].detail")


def check_mission_record(record, path: Path, error: type[Exception] = ValueError) -> dict:
    """``record`` (parsed from ``path``) if it is a whole mission record; else ``error`` naming
    the path, the field and the problem."""
    if not isinstance(record, dict):
        raise error(f"{path}: not a mission record (expected a JSON object)")
    missing = [k for k in MISSION_KEYS if k not in record]
    if missing:
        raise error(f"{path}: not a mission record: missing {', '.join(repr(k) for k in missing)}")
    try:
        _check(record)
    except _Bad as bad:
        raise error(f"{path}: damaged mission record: {bad.field}: {bad.problem}") from None
    return record
