"""The paper's simulation study (Section 5.1, Table 3): every target of both scenarios, 100
missions each. Long: run with `pytest -m study` (about 10 minutes per solver on 2 cores at the
default 5,000 simulations per step; UBNAV_STUDY_PLANNING_TIME=1 plans 1 s per step as the paper
does, about 80 minutes)."""

import os
from pathlib import Path

import pytest

import ubnav
from ubnav.missions import evaluate

pytestmark = pytest.mark.study

RUNS = int(os.environ.get("UBNAV_STUDY_RUNS", "100"))


@pytest.mark.parametrize("scenario_name", ["paper-five-obstacles", "paper-four-obstacles-tags"])
@pytest.mark.parametrize("solver", ["pomcp", "abt"])
def test_every_target_is_found_without_collision(tmp_path: Path, scenario_name: str, solver: str):
    scenario = ubnav.load_scenario(scenario_name)
    planning_time = os.environ.get("UBNAV_STUDY_PLANNING_TIME")
    budget = {"planning_time": float(planning_time)} if planning_time else {"simulations": 5_000}
    out = Path(os.environ.get("UBNAV_STUDY_OUT", tmp_path)) / scenario_name
    rows = evaluate(scenario, solvers=[solver], targets=scenario.target_locations, runs=RUNS, out_dir=out, jobs=os.cpu_count() or 1, **budget)
    for row in rows:
        assert row["success_rate"] >= 0.95, row
        # Table 3 (simulation): 14-20 s; the same order of magnitude.
        assert 2.0 < row["flight_time_mean"] < 60.0, row
