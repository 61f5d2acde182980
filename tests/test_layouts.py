"""Rooms that are not the paper's: the geodesic routes (`scenario check`), generated layouts
(`scenario generate`), a suite evaluation (`eval DIR`) and a route closed mid-mission."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from pathlib import Path

import pytest

import ubnav
from ubnav._core import Scenario, ScenarioError, scenario_routes
from ubnav.layouts import LAYOUTS, generate
from ubnav.missions import run_mission

#: A wall with two doors; the one on the straight way closes at 2 s (a [[changes]] obstacle).
TWO_DOORS = Path(__file__).parent.parent / "scenarios" / "layouts" / "two-doors-closing.toml"


def ubnav_cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    # Wide enough that the tables' cells are not wrapped.
    out = subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=300, env=os.environ | {"COLUMNS": "250"})
    assert not check or out.returncode == 0, out.stderr
    return out


def test_check_prints_routes_and_refuses_an_unreachable_target(tmp_path):
    out = ubnav_cli("scenario", "check", "--json", "paper-five-obstacles")
    routes = json.loads(out.stdout)["routes"]
    assert [r["target"] for r in routes] == [[1.0, 3.0, 0.15], [1.0, 6.5, 0.15], [5.0, 1.0, 0.15], [5.0, 6.0, 0.15]]
    assert all(r["length"] >= r["straight"] - 0.2 for r in routes)
    # Both doors narrower than the UAV's 0.6 m sphere: the target behind the wall is refused.
    narrow = TWO_DOORS.read_text().split("\n[[changes]]")[0].replace("max = [1.0, 3.1, 2.5]", "max = [1.45, 3.1, 2.5]").replace("min = [2.4, 2.9, 0.0]", "min = [1.95, 2.9, 0.0]").replace("max = [5.6, 3.1, 2.5]", "max = [6.1, 3.1, 2.5]").replace("min = [7.0, 2.9, 0.0]", "min = [6.55, 2.9, 0.0]")
    f = tmp_path / "narrow.toml"
    f.write_text(narrow)
    out = ubnav_cli("scenario", "check", str(f), check=False)
    assert out.returncode != 0
    assert "target.locations[0]" in out.stderr and "[6.3, 5.0, 0.15]" in out.stderr and "cannot be reached" in out.stderr, out.stderr


@pytest.mark.parametrize("kind", LAYOUTS)
def test_generated_layouts_are_valid_deterministic_and_need_a_way_round(kind):
    text = generate(kind, (8.0, 8.0, 2.5), 3, 3, tags=kind == "rooms")
    assert generate(kind, (8.0, 8.0, 2.5), 3, 3, tags=kind == "rooms") == text
    assert generate(kind, (8.0, 8.0, 2.5), 4, 3, tags=kind == "rooms") != text
    assert text.startswith(f"# A generated {kind} layout")
    scenario = Scenario.from_toml(text, kind)
    routes = scenario_routes(scenario)
    assert len(routes) == 3
    for r in routes:
        assert r["length"] >= r["straight"] + 0.3, r
    if kind == "rooms":
        assert "tags = [" in text


def test_generator_refuses_bad_arguments():
    with pytest.raises(ValueError, match="--layout"):
        generate("cave", (8.0, 8.0, 2.5), 0)
    with pytest.raises(ValueError, match="--size"):
        generate("maze", (2.0, 8.0, 2.5), 0)
    with pytest.raises(ValueError, match="--tags"):
        generate("maze", (8.0, 8.0, 2.5), 0, tags=True)


def test_generate_cli_writes_the_same_file_for_the_same_seed(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    for f in (a, b):
        ubnav_cli("scenario", "generate", "--layout", "shelves", "--size", "8,8,2.5", "--seed", "5", "--out", str(f))
    assert a.read_text() == b.read_text()
    assert "ubnav scenario generate --layout shelves --size 8,8,2.5 --seed 5 --targets 3" in a.read_text()
    ubnav_cli("scenario", "check", str(a))


def test_eval_over_a_directory_prints_one_table(tmp_path):
    layouts = tmp_path / "layouts"
    layouts.mkdir()
    for kind in ("shelves", "maze"):
        (layouts / f"{kind}-1.toml").write_text(generate(kind, (8.0, 8.0, 2.5), 1, 1))
    out = ubnav_cli("eval", str(layouts), "--runs", "1", "--simulations", "50", "--out", str(tmp_path / "suite"))
    assert "shelves-1" in out.stdout and "maze-1" in out.stdout
    suite = json.loads((tmp_path / "suite" / "suite.json").read_text())
    assert [(r["scenario"], r["missions"]) for r in suite["scenarios"]] == [("maze-1", 1), ("shelves-1", 1)]
    assert [g["group"] for g in suite["groups"]] == ["maze", "shelves"]


@pytest.mark.parametrize("solver", ["pomcp", "abt"])
def test_a_wall_closing_the_route_sends_the_uav_through_the_other_door(solver):
    # Three missions: the left door leaves the UAV's sphere 0.4 m each side, and one mission in
    # ten grazes its edge on the drifting estimate (docs/missions.md: 90-100% per solver).
    scenario = ubnav.Scenario.load(TWO_DOORS)
    records = [run_mission(scenario, (6.3, 5.0, 0.15), solver=solver, seed=seed, simulations=3000) for seed in range(3)]
    outcomes = [r["outcome"] for r in records]
    assert outcomes.count("detected") >= 2, outcomes
    for record in records:
        # Through the left door: the UAV crossed the wall's line at x < 2.4.
        crossing = [s["true_pose"] for s, n in zip(record["records"], record["records"][1:]) if s["true_pose"][1] < 3.0 <= n["true_pose"][1]]
        assert record["outcome"] != "detected" or (crossing and crossing[0][0] < 2.4), crossing
    # Without waiting at the door: the route through it is 17 s at 0.6 m/s after the 2 s before
    # the change; a tree that tried every action everywhere held the UAV there for 20-45 s more.
    times = [r["flight_time"] for r in records if r["outcome"] == "detected"]
    assert max(times) < 40.0, times
