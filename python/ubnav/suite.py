"""`ubnav eval` over several scenarios (a directory of them, or a list): one evaluation per
scenario under ``OUT/NAME/``, summarised per scenario and per group of scenarios (a generated
layout's kind: the name less its ``-SEED``) in ``OUT/suite.json`` and ``OUT/suite.csv``.

Flight times are compared with the geodesic route from the start (``scenario_routes``) flown at
the actions' fastest horizontal speed: ``route ratio`` is a successful mission's flight time
over that time (its median over the missions).
"""

from __future__ import annotations

import csv
import io
import json
import re
import statistics
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path

from ubnav._core import Scenario, scenario_routes
from ubnav.files import write_text
from ubnav.missions import RUN_FILE, evaluate
from ubnav.scenarios import load_scenario

SUITE_FIELDS = ("group", "scenario", "solver", "missions", "success_rate", "collision_rate", "timeout_rate", "flight_time_median", "route_ratio_median")


def scenario_files(specs: Sequence[str]) -> list[str]:
    """The scenarios named by ``specs``: each a file, a built-in name, or a directory (its
    ``*.toml`` files in name order)."""
    files: list[str] = []
    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            found = sorted(str(p) for p in path.glob("*.toml"))
            if not found:
                raise ValueError(f"{spec}: the directory holds no scenario (*.toml) files")
            files += found
        else:
            files.append(spec)
    return files


def group_of(name: str) -> str:
    """A generated layout's kind (``maze-7`` → ``maze``); other names are their own group."""
    return re.sub(r"-\d+$", "", name)


def horizontal_speed(scenario: Scenario) -> float:
    """The actions' fastest horizontal speed (m/s)."""
    actions = tomllib.loads(scenario.to_toml())["actions"]
    return max(a["forward"] ** 2 + a["lateral"] ** 2 for a in actions["list"]) ** 0.5


def evaluate_suite(specs: Sequence[str], *, solvers: Sequence[str], runs: int, out_dir: Path, on_scenario: Callable[[Scenario, int], Callable[[dict], None]] | None = None, **options) -> tuple[list[dict], list[dict]]:
    """Evaluates every scenario of ``specs`` (their own target locations) with ``evaluate``'s
    ``options`` (jobs, ray, seed, planning_time, simulations); returns the per-scenario rows and the
    per-group rows, also written to ``suite.json`` and ``suite.csv``."""
    scenarios = [load_scenario(s) for s in scenario_files(specs)]
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise ValueError(f"scenario names must differ (each is evaluated under OUT/NAME): {', '.join(sorted({n for n in names if names.count(n) > 1}))}")
    per_scenario, per_group = [], {}
    for scenario in scenarios:
        # Refuses a scenario with an unreachable target before anything flies.
        routes = scenario_routes(scenario)
        targets = [tuple(r["target"]) for r in routes]
        on_run = on_scenario(scenario, len(solvers) * len(targets) * runs) if on_scenario else None
        out = out_dir / scenario.name
        evaluate(scenario, solvers=solvers, targets=targets, runs=runs, out_dir=out, on_run=on_run, **options)
        speed = horizontal_speed(scenario)
        for solver in solvers:
            results = [(json.loads(p.read_text()), int(m["target"])) for p in (out / "runs").glob(f"{solver}-target*-run*.json") if (m := RUN_FILE.match(p.name)) and m["solver"] == solver and int(m["run"]) < runs]
            row = _row(group_of(scenario.name), scenario.name, solver, [(r, routes[t]["length"] / speed) for r, t in results])
            per_scenario.append(row)
            per_group.setdefault((row["group"], solver), []).extend((r, routes[t]["length"] / speed) for r, t in results)
    groups = [_row(group, "(all)", solver, results) for (group, solver), results in sorted(per_group.items())]
    _write(out_dir, per_scenario, groups)
    return per_scenario, groups


def _row(group: str, scenario: str, solver: str, results: list[tuple[dict, float]]) -> dict:
    n = len(results)
    rate = lambda outcome: sum(r["outcome"] == outcome for r, _ in results) / n  # noqa: E731
    detected = [(r["flight_time"], route_time) for r, route_time in results if r["outcome"] == "detected"]
    return {
        "group": group,
        "scenario": scenario,
        "solver": solver,
        "missions": n,
        "success_rate": rate("detected"),
        "collision_rate": rate("collision"),
        "timeout_rate": rate("timeout"),
        "flight_time_median": statistics.median(t for t, _ in detected) if detected else None,
        "route_ratio_median": statistics.median(t / rt for t, rt in detected) if detected else None,
    }


def _write(out_dir: Path, per_scenario: list[dict], groups: list[dict]) -> None:
    write_text(out_dir / "suite.json", json.dumps({"scenarios": per_scenario, "groups": groups}, indent=2), "suite summary")
    table = io.StringIO(newline="")
    w = csv.DictWriter(table, fieldnames=SUITE_FIELDS)
    w.writeheader()
    for row in [*per_scenario, *groups]:
        w.writerow(row)
    write_text(out_dir / "suite.csv", table.getvalue(), "suite summary")
