"""The one check of a loaded mission record (``mission.json``), shared by ``ubnav report`` and
``ubnav export``. A record is validated against the JSON Schema that the core generates from
the record types that write it (``_core.mission_record_schema``), so the check cannot drift
from the writer; a damaged or hand-edited record is an error naming the field
(``records[0].belief: missing``) instead of a ``KeyError``, ``IndexError`` or ``TypeError``
deep inside a figure or the bag writer. What a schema does not say (one step record per step,
one pose per trajectory time) is checked after it."""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import jsonschema

from ubnav import _core


def is_finite_number(v) -> bool:
    """Whether a parsed JSON value is a finite number (bool is an int in Python, but true is not
    a time)."""
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


@cache
def mission_record_schema() -> dict:
    """The JSON Schema of a mission record, from the core."""
    return json.loads(_core.mission_record_schema())


# Python's json reads NaN and Infinity, which no record holds: a number must be finite.
_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("number", lambda _, v: is_finite_number(v)),
)


class _Bad(Exception):
    """A field of the record and what is wrong with it."""

    def __init__(self, field: str, problem: str):
        super().__init__(field, problem)
        self.field, self.problem = field, problem


def _show(v) -> str:
    """A value as the JSON it came from (null, "here"), shortened."""
    text = json.dumps(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _field(path) -> str:
    """A path into the record as it reads in the docs: ``records[0].belief``."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _resolve(schema: dict) -> dict:
    ref = schema.get("$ref")
    return mission_record_schema()["$defs"][ref.rsplit("/", 1)[-1]] if ref else schema


def _expected(schema: dict) -> str:
    """What a value of ``schema`` must be, in words (null, where allowed, goes unsaid)."""
    schema = _resolve(schema)
    choices = schema.get("anyOf") or schema.get("oneOf")
    if choices:
        values = [v for c in choices for v in (c.get("enum") or ([c["const"]] if "const" in c else []))]
        if values:
            return "one of " + ", ".join(values)
        return _expected(next(c for c in choices if c.get("type") != "null"))
    types = schema.get("type", [])
    kind = next(t for t in ([types] if isinstance(types, str) else types) if t != "null")
    if kind == "array" and schema.get("minItems") is not None and schema.get("minItems") == schema.get("maxItems"):
        return f"{schema['minItems']} numbers" if _resolve(schema["items"]).get("type") == "number" else f"a list of {schema['minItems']}"
    if kind == "integer" and schema.get("minimum") == 0:
        return "a whole number ≥ 0"
    return {"number": "a finite number", "integer": "a whole number", "string": "a string", "object": "an object", "array": "a list", "boolean": "true or false"}[kind]


def _problem(error: jsonschema.ValidationError) -> _Bad:
    path = list(error.absolute_path)
    if error.validator == "required":
        missing = next(k for k in error.validator_value if k not in error.instance)
        return _Bad(_field([*path, missing]), "missing")
    return _Bad(_field(path) or "(record)", f"must be {_expected(error.schema)}, got {_show(error.instance)}")


def _lengths(r: dict) -> None:
    if len(r["records"]) != r["steps"]:
        raise _Bad("records", f"has {len(r['records'])} steps but 'steps' is {r['steps']}")
    t = r["trajectory"]
    if len(t["estimated_pose"]) != len(t["time"]):
        raise _Bad("trajectory.estimated_pose", f"has {len(t['estimated_pose'])} poses for {len(t['time'])} times")
    # A real vehicle's true pose is unknown: none at all, or one per time.
    if t["true_pose"] and len(t["true_pose"]) != len(t["time"]):
        raise _Bad("trajectory.true_pose", f"has {len(t['true_pose'])} poses for {len(t['time'])} times")
    # A mission that ended before its first action (a failed take-off) may have flown nothing.
    if not t["time"] and r["steps"] > 0:
        raise _Bad("trajectory.time", f"is empty, but the mission took {r['steps']} steps")


def check_mission_record(record, path: Path, error: type[Exception] = ValueError) -> dict:
    """``record`` (parsed from ``path``) if it is a whole mission record; else ``error`` naming
    the path, the field and the problem."""
    if not isinstance(record, dict):
        raise error(f"{path}: not a mission record (expected a JSON object)")
    missing = [k for k in mission_record_schema()["required"] if k not in record]
    if missing:
        raise error(f"{path}: not a mission record: missing {', '.join(repr(k) for k in missing)}")
    try:
        bad = jsonschema.exceptions.best_match(_Validator(mission_record_schema()).iter_errors(record))
        if bad is not None:
            raise _problem(bad)
        _lengths(record)
    except _Bad as bad:
        raise error(f"{path}: damaged mission record: {bad.field}: {bad.problem}") from None
    return record
