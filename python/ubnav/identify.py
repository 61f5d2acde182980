"""`ubnav identify`: the closed-loop step-response tables the POMDP transition uses."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from ubnav import _core
from ubnav._core import Scenario
from ubnav.files import read_text

LOOPS = ("velocity", "velocity_reversal", "heading", "altitude")


def read_log(path: Path) -> tuple[list[float], list[float], list[float]]:
    """A CSV flight log with columns ``time``, ``reference``, ``measured`` (a header row)."""
    with io.StringIO(read_text(path, "flight log")) as f:
        reader = csv.DictReader(f)
        missing = {"time", "reference", "measured"} - set(reader.fieldnames or [])
        if missing:
            raise ValueError(f"{path}: missing column(s) {', '.join(sorted(missing))}; expected time,reference,measured")
        columns: tuple[list[float], list[float], list[float]] = ([], [], [])
        for line, row in enumerate(reader, start=2):
            for column, key in zip(columns, ("time", "reference", "measured")):
                try:
                    column.append(float(row[key]))
                except (TypeError, ValueError):
                    raise ValueError(f"{path}: line {line}: {key} {row[key]!r} is not a number") from None
    return columns


def identify(scenario: Scenario, log: Path | None = None, loop: str | None = None) -> dict:
    """The scenario's step-response tables: all four measured on the built-in simulator, or
    the scenario's own with ``loop`` replaced by the response in ``log`` (for
    ``velocity_reversal``, a log of a reversal: the reference from the largest speed to its
    opposite)."""
    if log is None:
        return _core.identify_simulated(scenario)
    if loop not in LOOPS:
        raise ValueError(f"--loop must be one of {', '.join(LOOPS)} with --log")
    tables = json.loads(scenario.to_json())["step_response"]
    duration = json.loads(scenario.to_json())["actions"]["duration"]
    columns = read_log(log)
    try:
        tables[loop] = _core.response_from_log(*columns, tables["dt"], duration)
    except ValueError as e:
        # The core's message names the row and column; the path names the log.
        raise ValueError(f"{log}: {e}") from None
    return tables


def identify_vehicle(scenario: Scenario, connection: str, logs: Path | None = None, abort: _core.MissionAbort | None = None, repeats: int = 1) -> dict:
    """The step-response tables and the hover noise measured by flying ``repeats`` rounds of
    the manoeuvres on the MAVLink vehicle at ``connection`` (docs/vehicles.md), each table the
    mean of all its loop's steps; each step's log is written to
    ``logs/STEP.csv`` (columns time,reference,measured, readable by ``ubnav identify --log``)
    when ``logs`` is given, also when a loop does not settle within an action (a ValueError
    with each step's table) and, for the steps flown, when the flight stops early (the
    VehicleError or KeyboardInterrupt raised again)."""
    try:
        identified = _core.identify_vehicle(scenario, connection, repeats=repeats, abort=abort)
    except (_core.VehicleError, KeyboardInterrupt) as stopped:
        if logs is None or not getattr(stopped, "logs", None):
            raise
        _write_logs(logs, stopped.logs)
        raise type(stopped)(f"{stopped} (the logs of the steps flown are in {logs})") from stopped
    if logs is not None:
        _write_logs(logs, identified["logs"])
    if identified["step_response"] is None:
        unrested = f"; begun before the vehicle was at rest: {', '.join(identified['unrested'])}" if identified["unrested"] else ""
        raise ValueError(f"no step-response tables: {identified['problem']}{unrested}" + (f" (the logs are in {logs})" if logs is not None else ""))
    return identified


def _write_logs(directory: Path, logs: dict) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name, rows in logs.items():
        text = "time,reference,measured\n" + "".join(f"{t:.6f},{r:.6f},{m:.6f}\n" for t, r, m in rows)
        (directory / f"{name}.csv").write_text(text)


def as_toml(tables: dict, noise: dict | None = None, heading_flown: bool = True, repeats: int = 1) -> str:
    row = lambda values: "[" + ", ".join(f"{v:.3f}" for v in values) + "]"  # noqa: E731
    unflown = {
        "heading": None if heading_flown else "# heading: the scenario's own table, not flown (no action turns the vehicle, so no mission steps this loop)\n",
        # Only a vehicle's identification (noise measured) flies no reversal.
        "velocity_reversal": None if noise is None else "# velocity_reversal: not flown (a reversal needs twice a step's room), the velocity step's response; fly one and read its log with --log FILE --loop velocity_reversal\n",
    }
    body = "\n".join((unflown.get(name) or "") + f"{name} = {row(tables[name])}" for name in LOOPS)
    rounds = f"# Each table flown is the mean of its loop's steps over {repeats} rounds of the manoeuvres.\n" if repeats > 1 else ""
    text = f"[step_response]\n{rounds}dt = {tables['dt']}\n{body}\n"
    if noise is not None:
        text += f"\n[sensors]\n# The spread of the vehicle's readings in a hover ({noise['samples']} samples).\n"
        text += "".join(f"{key} = {noise[key]:.4f}\n" for key in ("velocity_sd", "heading_sd_deg", "altitude_sd"))
    return text
