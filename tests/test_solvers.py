"""POMCP from Python: on core problems, the UAV model and a Python-defined model."""

import json
import math
import subprocess
import sys

import pytest

import ubnav
from ubnav import _core
from ubnav.benchmarking import run_benchmark

from test_binding import PythonTiger


def test_episode_on_a_benchmark_problem_is_reproducible():
    a = _core.run_episode("rocksample-7-8", seed=3, simulations=3000)
    b = _core.run_episode("rocksample-7-8", seed=3, simulations=3000)
    assert {k: v for k, v in a.items() if k != "timing"} == {k: v for k, v in b.items() if k != "timing"}
    assert a["terminal"] and a["steps"] < 100
    assert a["simulations"] == 3000 * a["steps"]


def test_episode_on_the_uav_model():
    model = ubnav.UavModel(ubnav.Scenario.builtin("paper-five-obstacles"), target=2)
    r = _core.run_episode(model, seed=1, simulations=300, max_steps=5)
    assert 1 <= r["steps"] <= 5 and r["model_steps"] > r["simulations"]


def test_pomcp_plans_for_a_python_model():
    # Ten listens at the tiger: POMCP must not open a door blindly every step (−45 a step on
    # average); with 3000 simulations it listens first and opens the likely-safe door.
    r = _core.run_episode(PythonTiger(), seed=2, simulations=3000, max_steps=4)
    assert r["steps"] == 4 and not r["terminal"]
    assert r["undiscounted_return"] > -100.0


def test_bad_budgets_and_names_are_clear_errors():
    with pytest.raises(ValueError, match="give a planning time or a number of simulations"):
        _core.run_episode("tiger")
    with pytest.raises(ValueError, match="planning_time must be a positive"):
        _core.run_episode("tiger", planning_time=-1.0)
    with pytest.raises(ubnav.ScenarioError, match="unknown problem"):
        _core.run_episode("chess", simulations=10)
    with pytest.raises(ValueError, match="knowledge must be"):
        _core.run_episode("tiger", simulations=10, knowledge="psychic")
    with pytest.raises(ValueError, match="leaf value must be"):
        _core.run_episode("tiger", simulations=10, leaf="oracle")


def test_heuristic_leaves_replace_rollouts():
    # RockSample's leaves valued by the fully observed MDP: a simulation steps the model only
    # down the tree (a few steps), where a rollout walks on to the exit (tens of steps).
    rollout = _core.run_episode("rocksample-7-8", seed=1, simulations=2000, max_steps=1)
    heuristic = _core.run_episode("rocksample-7-8", seed=1, simulations=2000, max_steps=1, leaf="heuristic")
    assert heuristic["model_steps"] / heuristic["simulations"] < 5
    assert rollout["model_steps"] / rollout["simulations"] > 10


def test_benchmark_summary_statistics():
    s = run_benchmark("rocksample-7-8", runs=3, simulations=2000, seed=10)
    assert s.runs == 3 and s.simulations_per_step == 2000
    assert s.stderr > 0 and s.terminal_rate == 1.0


def test_benchmark_exploration_constant_reaches_the_solver():
    # Tiger's random-rollout returns spread over hundreds: with c at one reward range (110, the
    # default) POMCP opens doors blindly; at the returns' range (2200) it listens first
    # (tests the core's evaluation::both_solvers_find_the_tiger_policy_with_c_at_the_return_range).
    default = run_benchmark("tiger", runs=3, simulations=1000, max_steps=30)
    wide = run_benchmark("tiger", runs=3, simulations=1000, max_steps=30, exploration=2200.0)
    assert (default.exploration, wide.exploration) == (None, 2200.0)
    assert wide.mean > default.mean + 20, (default.mean, wide.mean)


def test_benchmark_and_bench_commands():
    out = subprocess.run([sys.executable, "-m", "ubnav", "benchmark", "tag", "--simulations", "500", "--runs", "2", "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"mean", "stderr", "runs", "mean_steps", "simulations_per_step"} <= data.keys()
    out = subprocess.run([sys.executable, "-m", "ubnav", "benchmark", "tag"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--planning-time" in out.stderr
    out = subprocess.run([sys.executable, "-m", "ubnav", "bench", "--json", "--seconds", "0.05"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    problems = {r["problem"] for r in rows}
    assert problems == {"rocksample-7-8", "tag", "uav:paper-five-obstacles#3"}
    for r in rows:
        assert {"solver", "problem", "threads", "simulations_per_second", "model_steps_per_second", "bytes_per_entry"} <= r.keys()
        assert r["model_steps_per_second"] > 0
        # ABT reports the memory of its stored histories: at least an entry and a state (no
        # upper bound: in 0.05 s a slow machine stores few entries for the tree's fixed cost).
        assert (r["bytes_per_entry"] is not None) == (r["solver"] == "abt")
        if r["solver"] == "abt":
            assert r["bytes_per_entry"] > 24 and math.isfinite(r["bytes_per_entry"])


def test_abt_runs_on_benchmarks_the_uav_model_and_python_models():
    a = _core.run_episode("rocksample-7-8", solver="abt", seed=3, simulations=10000)
    b = _core.run_episode("rocksample-7-8", solver="abt", seed=3, simulations=10000)
    assert {k: v for k, v in a.items() if k != "timing"} == {k: v for k, v in b.items() if k != "timing"}
    assert a["terminal"] and a["discounted_return"] > 5.0
    r = _core.run_episode(PythonTiger(), solver="abt", seed=2, simulations=2000, max_steps=4)
    assert r["steps"] == 4
    t = _core.measure_search("tag", solver="abt", seconds=0.05)
    assert t["simulations_per_second"] > 0


def test_abt_flies_a_mission():
    from ubnav.missions import run_mission

    record = run_mission(ubnav.load_scenario("paper-five-obstacles"), (5.0, 1.0, 0.15), solver="abt", simulations=1000, seed=1)
    assert record["solver"] == "abt" and record["outcome"] == "detected"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        # Used to panic in Duration::from_secs_f64 and to abort on the allocation.
        ({"planning_time": 1e300}, "planning_time must be a positive number of seconds, at most 86400"),
        ({"planning_time": float("nan")}, "planning_time must be a positive number of seconds"),
        ({"simulations": 10, "particles": 100_000_000}, "particles must be at most 1000000"),
        ({"simulations": 10, "particles": 0}, "particles must be at least 1"),
    ],
)
def test_episode_arguments_beyond_the_limits_are_value_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        _core.run_episode("tiger", **kwargs)


def test_search_measurement_time_is_bounded():
    with pytest.raises(ValueError, match="seconds must be a positive number of seconds, at most 86400"):
        _core.measure_search("tiger", seconds=1e300)


def test_the_stubs_solver_names_are_the_cores():
    # The stub cannot import the binding, so it spells the names out; this keeps them equal.
    import ast
    import typing
    from pathlib import Path

    stub = ast.parse((Path(ubnav.__file__).parent / "_core.pyi").read_text())
    alias = next(n.value for n in stub.body if isinstance(n, ast.Assign) and [t.id for t in n.targets] == ["SolverName"])
    literal = eval(compile(ast.Expression(alias), "_core.pyi", "eval"), {"Literal": typing.Literal})
    assert typing.get_args(literal) == _core.SOLVERS
    assert [s["name"] for s in _core.solver_catalog()] == list(_core.SOLVERS)
    assert {s["name"]: s["leaf"] for s in _core.solver_catalog()} == {"pomcp": "rollout", "abt": "heuristic"}


def test_the_cli_offers_the_cores_solvers(capsys):
    from ubnav.cli import build_parser

    for name in _core.SOLVERS:
        assert build_parser().parse_args(["run", "paper-five-obstacles", "--solver", name]).solver == name
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--help"])
    assert "{" + ",".join(_core.SOLVERS) + "}" in capsys.readouterr().out
