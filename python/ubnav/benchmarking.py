"""Solver quality (`ubnav benchmark`) and speed (`ubnav bench`) on the standard problems."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass

from ubnav import _core

SOLVERS = _core.SOLVERS
BENCH_PROBLEMS = ("rocksample-7-8", "tag", "uav:paper-five-obstacles#3")


@dataclass
class BenchmarkSummary:
    problem: str
    solver: str
    runs: int
    mean: float
    stderr: float
    mean_steps: float
    simulations_per_step: float
    terminal_rate: float
    knowledge: str | None
    leaf: str | None
    exploration: float | None
    planning_time: float | None
    simulations: int | None
    threads: int
    seed: int

    def as_dict(self) -> dict:
        return asdict(self)


def run_benchmark(
    problem: str,
    *,
    solver: str = "pomcp",
    runs: int,
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    threads: int = 1,
    knowledge: str | None = None,
    leaf: str | None = None,
    exploration: float | None = None,
    max_steps: int = 200,
    on_episode: Callable[[dict], None] | None = None,
) -> BenchmarkSummary:
    """Runs ``runs`` episodes (seeds ``seed``, ``seed + 1``, ...) and summarises the
    discounted return as mean ± standard error. ``leaf``: ``"rollout"`` or ``"heuristic"``
    (the model's value estimate at new leaves); ``knowledge``: ``"legal"`` or ``"smart"``;
    ``exploration``: the UCB1 constant c (default: the model's reward range ``r_max − r_min``).
    What is ``None`` is the problem's default: a UAV problem's scenario ``[planner]`` settings
    (its planning time too), else the solver's.

    >>> run_benchmark("tiger", runs=2, simulations=200, max_steps=5).runs
    2
    """
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; available: {', '.join(SOLVERS)}")
    if runs < 1:
        raise ValueError("runs must be at least 1")
    episodes = []
    for i in range(runs):
        episode = _core.run_episode(
            problem,
            solver=solver,
            seed=seed + i,
            planning_time=planning_time,
            simulations=simulations,
            threads=threads,
            max_steps=max_steps,
            knowledge=knowledge,
            leaf=leaf,
            exploration=exploration,
        )
        episodes.append(episode)
        if on_episode:
            on_episode(episode)
    returns = [e["discounted_return"] for e in episodes]
    mean = sum(returns) / runs
    sd = math.sqrt(sum((r - mean) ** 2 for r in returns) / (runs - 1)) if runs > 1 else 0.0
    steps = sum(e["steps"] for e in episodes)
    return BenchmarkSummary(
        problem=problem,
        solver=solver,
        runs=runs,
        mean=mean,
        stderr=sd / math.sqrt(runs),
        mean_steps=steps / runs,
        simulations_per_step=sum(e["simulations"] for e in episodes) / max(steps, 1),
        terminal_rate=sum(e["terminal"] for e in episodes) / runs,
        knowledge=knowledge,
        leaf=leaf,
        exploration=exploration,
        planning_time=planning_time,
        simulations=simulations,
        threads=threads,
        seed=seed,
    )


def run_bench(seconds: float = 1.0, problems: tuple[str, ...] = BENCH_PROBLEMS, model_steps: int = 2_000_000) -> list[dict]:
    """Simulations (ABT: episodes) and model steps per second per solver, problem and thread
    count, plus the raw generative-model speed (solver "model"); ABT rows also give the bytes
    of its stored policy per history entry (``bytes_per_entry``, else None); model rows give the
    preferred-action look-ups per second (``preferred_actions_per_second``) too."""
    thread_counts = sorted({1, os.cpu_count() or 1})
    rows = []
    for problem in problems:
        raw = _core.measure_model_steps(problem, steps=model_steps)
        preferred = _core.measure_preferred_actions(problem)
        rows.append({"solver": "model", "problem": problem, "threads": 1, "simulations_per_second": 0.0, "model_steps_per_second": raw["model_steps_per_second"], "preferred_actions_per_second": preferred, "bytes_per_entry": None})
        for solver in SOLVERS:
            for threads in thread_counts:
                t = _core.measure_search(problem, solver=solver, seconds=seconds, threads=threads)
                rows.append({"solver": solver, "problem": problem, "threads": threads, "simulations_per_second": t["simulations_per_second"], "model_steps_per_second": t["model_steps_per_second"], "bytes_per_entry": t["bytes_per_entry"]})
    return rows
