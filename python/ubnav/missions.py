"""Simulated missions (`ubnav run`, `ubnav demo`), flights of a real vehicle (`ubnav run --vehicle`)
and their Monte Carlo evaluation (`ubnav eval`)."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ubnav import _core
from ubnav._core import Scenario
from ubnav.engine import MissionJob, MissionResult, fly, make_runner
from ubnav.files import make_dir, read_json, write_text
from ubnav.logs.mission_log import LogError, MissionLog
from ubnav.logs.record import is_finite_number
from ubnav.outcomes import SUMMARISED

Target = tuple[float, float, float]

SUMMARY_FIELDS = (
    "solver",
    "target",
    "runs",
    *(k.rate for k in SUMMARISED),
    "flight_time_mean",
    "flight_time_sd",
    "return_mean",
    "return_stderr",
    "tag_fixes_mean",
    "tag_fix_rate",
    "belief_coverage_95",
    "belief_nees_mean",
)


def parse_target(text: str) -> Target:
    """``"X,Y,Z"`` → a point; raises ValueError naming the problem.

    >>> parse_target("5, 6, 0.15")
    (5.0, 6.0, 0.15)
    """
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3:
        raise ValueError(f"target {text!r} must be X,Y,Z (three numbers separated by commas)")
    try:
        x, y, z = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"target {text!r} must be X,Y,Z with numbers") from None
    return (x, y, z)


def parse_targets(text: str) -> list[Target]:
    """``"X,Y,Z;X,Y,Z"`` → the points; an empty list, an empty entry or a point given twice
    (which would fly and count the same missions twice) is a ValueError.

    >>> parse_targets("5,1,0.15;5,6,0.15")
    [(5.0, 1.0, 0.15), (5.0, 6.0, 0.15)]
    """
    targets = [parse_target(t) for t in _entries(text, "--targets", ";", "X,Y,Z")]
    _no_duplicates(targets, "--targets", lambda t: f"({t[0]:g}, {t[1]:g}, {t[2]:g})")
    return targets


def parse_solvers(text: str, known: Sequence[str]) -> list[str]:
    """``"pomcp,abt"`` → the names, each one of ``known``, none twice.

    >>> parse_solvers("pomcp, abt", ["pomcp", "abt"])
    ['pomcp', 'abt']
    """
    solvers = _entries(text, "--solvers", ",", "NAME")
    unknown = [s for s in solvers if s not in known]
    if unknown:
        raise ValueError(f"--solvers: unknown solver(s) {', '.join(unknown)}; available: {', '.join(known)}")
    _no_duplicates(solvers, "--solvers", str)
    return solvers


def _entries(text: str, option: str, sep: str, form: str) -> list[str]:
    if not text.strip():
        raise ValueError(f"{option} is empty; give at least one {form}")
    entries = [e.strip() for e in text.split(sep)]
    if not all(entries):
        raise ValueError(f"{option} {text!r} has an empty entry (entries are {form}, separated by {sep!r})")
    return entries


def _no_duplicates(items: list, option: str, show: Callable) -> None:
    seen = []
    for item in items:
        if item in seen:
            raise ValueError(f"{option} names {show(item)} twice")
        seen.append(item)


def run_mission(
    scenario: Scenario,
    target: Target,
    *,
    solver: str = "pomcp",
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    threads: int = 1,
    realtime: bool = False,
    observer: Callable[[str, str], None] | None = None,
    camera=None,
) -> dict:
    """One simulated mission; returns its record (the content of ``mission.json``).
    ``observer(kind, payload_json)`` sees it while it flies (a :class:`MissionLog`). The
    target is any three numbers (a tuple, a list, a numpy array). With ``sensors.camera =
    "rendered"`` the tags and the target are read from rendered images (or by ``camera``, a
    :class:`ubnav.perception.RenderedCameras`).

    >>> import ubnav
    >>> record = run_mission(ubnav.load_scenario("paper-five-obstacles"), (5.0, 1.0, 0.15), simulations=200)
    >>> record["outcome"] in ("detected", "collision", "out_of_region", "timeout")
    True
    """
    text = _core.simulate_mission(
        scenario,
        target,
        solver=solver,
        seed=seed,
        planning_time=planning_time,
        simulations=simulations,
        threads=threads,
        realtime=realtime,
        observer=observer,
        camera=camera if camera is not None else rendered_cameras(scenario, target, seed),
    )
    return json.loads(text)


def rendered_cameras(scenario: Scenario, target: Target, seed: int):
    """The rendered cameras of a scenario with ``sensors.camera = "rendered"``, else None.

    >>> import ubnav
    >>> rendered_cameras(ubnav.load_scenario("paper-four-obstacles-tags"), (2.65, -2.33, 0.15), 0) is None
    True
    """
    if json.loads(scenario.to_json())["sensors"]["camera"] != "rendered":
        return None
    from ubnav.perception import RenderedCameras, ScenarioPerception

    return RenderedCameras(ScenarioPerception(scenario), target, seed=seed)


def fly_mission(
    scenario: Scenario,
    connection: str,
    target: Target,
    *,
    solver: str = "pomcp",
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    threads: int = 1,
    abort: _core.MissionAbort | None = None,
    observer: Callable[[str, str], None] | None = None,
    camera=None,
) -> dict:
    """One mission flown on the MAVLink vehicle at ``connection`` (docs/vehicles.md), in real
    time, the target prior centred at ``target``; Ctrl-C or ``abort.abort()`` lands it.
    ``observer`` sees it while it flies, as in :func:`run_mission`. ``camera`` (a
    :class:`ubnav.perception.LiveCameras`) reads the tags and the target from the vehicle's
    cameras instead of LANDING_TARGET messages."""
    text = _core.fly_vehicle(scenario, connection, target, solver=solver, seed=seed, planning_time=planning_time, simulations=simulations, threads=threads, abort=abort, observer=observer, camera=camera)
    return json.loads(text)


def fly_logged(scenario: Scenario, target: Target, out_dir: Path, *, vehicle: str | None = None, live_port: int | None = None, on_live: Callable[[MissionLog], None] | None = None, on_step: Callable[[dict], None] | None = None, **options) -> tuple[dict, Path]:
    """One mission, simulated or on the MAVLink ``vehicle``, streamed to ``out_dir/mission.mcap``
    while it flies (and served live on ``live_port``, ``on_live`` called before take-off;
    ``on_step(step)`` after each action with its record); writes ``out_dir/mission.json`` and
    returns the record and its path."""
    _check_target(scenario, target)
    if vehicle is not None:
        _core.check_connection(vehicle)
    make_dir(out_dir, "mission directory", LogError)
    with MissionLog(scenario, target, out_dir / "mission.mcap", live_port=live_port) as log:
        if on_live is not None and live_port is not None:
            on_live(log)
        observer = _with_steps(log, on_step)
        record = fly_mission(scenario, vehicle, target, observer=observer, **options) if vehicle is not None else run_mission(scenario, target, observer=observer, **options)
    return record, write_mission(record, out_dir)


def _with_steps(log: MissionLog, on_step: Callable[[dict], None] | None) -> Callable[[str, str], None]:
    """``log`` as the mission's observer, telling ``on_step`` of each finished action too."""
    if on_step is None:
        return log

    def observe(kind: str, payload: str) -> None:
        log(kind, payload)
        if kind == "step_ended":
            on_step(json.loads(payload)["step"])

    return observe


def check_planning(scenario: Scenario, targets: Sequence[Target], solvers: Sequence[str], planning_time: float | None = None, simulations: int | None = None) -> None:
    """What the core checks of each target (in the region, not inside an obstacle) and of each
    solver's settings for the scenario (a budget it can plan with), before anything flies; a
    ValueError naming the problem.

    >>> import ubnav
    >>> check_planning(ubnav.load_scenario("paper-five-obstacles"), [(5.0, 1.0, 0.15)], ["pomcp", "abt"], simulations=100)
    """
    for target in targets:
        model = _core.UavModel(scenario, target)
        for solver in solvers:
            try:
                _core.Planner(model, solver=solver, planning_time=planning_time, simulations=simulations)
            except ValueError as e:
                raise ValueError(f"the {solver} planner: {e}") from None


def _check_target(scenario: Scenario, target: Target) -> None:
    """The core's check of a target (in the region, not inside an obstacle: a ScenarioError),
    before anything is written."""
    _core.UavModel(scenario, target)


def write_mission(record: dict, out_dir: Path) -> Path:
    """Writes ``record`` as ``out_dir/mission.json`` (the directory made as needed).

    >>> import tempfile, ubnav
    >>> record = run_mission(ubnav.load_scenario("paper-five-obstacles"), (5.0, 1.0, 0.15), simulations=100)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_mission(record, Path(d) / "m").name
    'mission.json'
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "mission.json"
    path.write_text(json.dumps(record))
    return path


def outcome_line(record: dict) -> str:
    """One line saying how the mission ended.

    >>> import ubnav
    >>> outcome_line(run_mission(ubnav.load_scenario("paper-five-obstacles"), (5.0, 1.0, 0.15), simulations=100)).startswith("paper-five-obstacles pomcp seed 0: ")
    True
    """
    line = (
        f"{record['scenario']} {record['solver']} seed {record['seed']}: {record['outcome']} after "
        f"{record['flight_time']:.1f} s ({record['steps']} actions), discounted return "
        f"{record['discounted_return']:.1f}, {record['tag_fixes']} tag fixes, {len(record['events'])} events"
    )
    return line + "".join(f"; error: {e['detail']}" for e in record["events"] if e["kind"] == "failed")


def _run_key(solver: str, target_index: int, run: int) -> str:
    return f"{solver}-target{target_index}-run{run:03d}"


# What decides a run's result besides its solver, target number and run number (its seed is
# seed + run): an evaluation resumes only with the same. --runs, --solvers and --jobs may change.
SETTINGS_FILE = "settings.json"


def _settings(scenario: Scenario, targets: Sequence[Target], seed: int, planning_time: float | None, simulations: int | None) -> dict:
    return {"scenario": scenario.to_toml(), "targets": [list(t) for t in targets], "seed": seed, "planning_time": planning_time, "simulations": simulations}


def check_settings(path: Path, has_runs: bool, settings: dict, what: str = "evaluation") -> None:
    """Refuses to resume into ``path``'s directory when its runs were made with other settings
    (or by a version that did not store them); otherwise stores ``settings`` at ``path``.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     check_settings(Path(d) / "settings.json", False, {"seed": 0})
    ...     check_settings(Path(d) / "settings.json", True, {"seed": 3})
    Traceback (most recent call last):
    ...
    ValueError: ... holds runs made with other settings (seed 0 then, 3 now); choose another --out or delete ... to start again
    """
    out_dir = path.parent
    if path.exists():
        stored = read_json(path, f"{what} settings")
        if not isinstance(stored, dict):
            raise ValueError(f"{path}: the {what} settings are not a JSON object; delete {out_dir} or choose another --out")
        differ = [k for k in settings if stored.get(k) != settings[k]]
        if differ and has_runs:
            raise ValueError(
                f"{out_dir} holds runs made with other settings ({_differences(stored, settings, differ)}); "
                f"choose another --out or delete {out_dir} to start again"
            )
    elif has_runs:
        raise ValueError(f"{out_dir} holds runs but no {path.name} saying how they were made; choose another --out or delete {out_dir} to start again")
    write_text(path, json.dumps(settings, indent=2), f"{what} settings")


def _differences(stored: dict, settings: dict, keys: list[str]) -> str:
    """``seed 0 then, 3 now; another scenario``."""
    parts = []
    for k in keys:
        if k == "scenario":
            parts.append("another scenario")
        else:
            parts.append(f"{k} {json.dumps(stored.get(k))} then, {json.dumps(settings[k])} now")
    return "; ".join(parts)


def _read_run(path: Path) -> dict:
    """A finished run's summary, checked: a damaged one is an error naming the file."""
    run = read_json(path, "run record")
    problem = _run_problem(run)
    if problem:
        raise ValueError(f"{path}: damaged run record ({problem}); delete the file to fly the run again")
    return run


def _run_problem(run) -> str | None:
    if not isinstance(run, dict):
        return "not a JSON object"
    if not isinstance(run.get("outcome"), str):
        return "'outcome' is missing or not a string"
    for key in ("flight_time", "discounted_return"):
        if not is_finite_number(run.get(key)):
            return f"'{key}' is missing or not a finite number"
    return None


def _summary_of(record: dict) -> dict:
    checked = sum(s.get("consistency") is not None for s in record["records"])
    keep = ("outcome", "flight_time", "discounted_return", "steps", "seed", "tag_fixes", "belief_coverage_95", "belief_nees_mean")
    return {k: record.get(k) for k in keep} | {"events": len(record["events"]), "belief_checked_steps": checked}


def _consistency(results: list[dict]) -> tuple[float | None, float | None]:
    """The belief's coverage and mean NEES over every checked step of ``results``."""
    weighted = [(r["belief_checked_steps"], r["belief_coverage_95"], r["belief_nees_mean"]) for r in results if r.get("belief_checked_steps") and is_finite_number(r.get("belief_coverage_95")) and is_finite_number(r.get("belief_nees_mean"))]
    steps = sum(n for n, _, _ in weighted)
    if not steps:
        return None, None
    return sum(n * c for n, c, _ in weighted) / steps, sum(n * e for n, _, e in weighted) / steps


def evaluate(
    scenario: Scenario,
    *,
    solvers: Sequence[str],
    targets: Sequence[Target],
    runs: int,
    out_dir: Path,
    jobs: int = 1,
    ray: str | None = None,
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    on_run: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Runs ``runs`` missions per solver and target (seeds ``seed .. seed + runs − 1``, the same
    for every solver and target) on ``jobs`` worker processes, or as Ray tasks with ``ray``
    (a cluster's address, or ``"local"``: a Ray instance with ``jobs`` workers started for it;
    :mod:`ubnav.engine`). Each finished run is kept under ``out_dir/runs``, so an
    interrupted evaluation resumes where it stopped; the first run of each solver and target
    keeps its full mission record and flight log (``.mission.json``, ``.mission.mcap``).
    ``on_run(summary)`` is told of each run kept (those of an earlier evaluation first).
    Returns the summary rows, also written as ``summary.json`` and ``summary.csv``; rows of
    other solvers whose runs an earlier evaluation left in ``out_dir`` are kept. Interrupted
    (Ctrl-C), it summarises the runs finished so far before the ``KeyboardInterrupt`` goes on,
    so that the directory can be reported.

    >>> import tempfile, ubnav
    >>> with tempfile.TemporaryDirectory() as d:
    ...     rows = evaluate(ubnav.load_scenario("paper-five-obstacles"), solvers=["pomcp"], targets=[(5.0, 1.0, 0.15)], runs=2, out_dir=Path(d), simulations=100)
    >>> rows[0]["runs"], 0.0 <= rows[0]["success_rate"] <= 1.0
    (2, True)
    """
    runner = make_runner(jobs, ray)
    plan = plan_evaluation(scenario, solvers=solvers, targets=targets, runs=runs, out_dir=out_dir, seed=seed, planning_time=planning_time, simulations=simulations)
    return fly_evaluations([plan], runner, on_run)[0]


@dataclass
class EvaluationPlan:
    """One evaluation directory: its settings checked, the runs kept from an earlier evaluation
    (``finished``) and the missions still to fly (``todo``, keyed by their run file).

    >>> import tempfile, ubnav
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plan = plan_evaluation(ubnav.load_scenario("paper-five-obstacles"), solvers=["pomcp"], targets=[(5.0, 1.0, 0.15)], runs=2, out_dir=Path(d), simulations=100)
    ...     len(plan.finished), [Path(job.key).name for job in plan.todo]
    (0, ['pomcp-target0-run000.json', 'pomcp-target0-run001.json'])
    """

    out_dir: Path
    runs_dir: Path
    solvers: list[str]
    targets: list[Target]
    runs: int
    finished: dict[Path, dict]
    todo: list[MissionJob]

    def keep(self, job: MissionJob, result: MissionResult) -> dict:
        """Writes a finished mission's run summary (and, for a logged run, its full record and
        flight log); returns the summary.

        >>> import tempfile, ubnav
        >>> from ubnav.engine import fly_job
        >>> with tempfile.TemporaryDirectory() as d:
        ...     plan = plan_evaluation(ubnav.load_scenario("paper-five-obstacles"), solvers=["pomcp"], targets=[(5.0, 1.0, 0.15)], runs=1, out_dir=Path(d), simulations=100)
        ...     summary = plan.keep(plan.todo[0], fly_job(plan.todo[0]))
        ...     sorted(p.name for p in plan.runs_dir.iterdir())
        ['pomcp-target0-run000.json', 'pomcp-target0-run000.mission.json', 'pomcp-target0-run000.mission.mcap']
        """
        path = Path(job.key)
        if result.mcap is not None:
            path.with_suffix(".mission.mcap").write_bytes(result.mcap)
            path.with_suffix(".mission.json").write_text(json.dumps(result.record))
        summary = _summary_of(result.record)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(summary))
        tmp.replace(path)
        self.finished[path] = summary
        return summary

    def summarise(self, complete: bool) -> list[dict]:
        """Writes ``summary.json`` and ``summary.csv`` and returns their rows: of every run when
        ``complete``, else of the runs finished so far.

        >>> import tempfile, ubnav
        >>> with tempfile.TemporaryDirectory() as d:
        ...     plan = plan_evaluation(ubnav.load_scenario("paper-five-obstacles"), solvers=["pomcp"], targets=[(5.0, 1.0, 0.15)], runs=1, out_dir=Path(d), simulations=100)
        ...     plan.summarise(complete=False)
        []
        """
        return _write_summary(self.out_dir, self.runs_dir, self.solvers, self.targets, self.runs, self.finished, complete)


def plan_evaluation(
    scenario: Scenario,
    *,
    solvers: Sequence[str],
    targets: Sequence[Target],
    runs: int,
    out_dir: Path,
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
) -> EvaluationPlan:
    """Checks an evaluation's settings against ``out_dir`` (see :func:`evaluate`), reads the runs
    kept there and lists the missions still to fly; nothing flies.

    >>> import tempfile, ubnav
    >>> with tempfile.TemporaryDirectory() as d:
    ...     len(plan_evaluation(ubnav.load_scenario("paper-five-obstacles"), solvers=["pomcp", "abt"], targets=[(5.0, 1.0, 0.15)], runs=3, out_dir=Path(d), simulations=100).todo)
    6
    """
    if runs < 1:
        raise ValueError("runs must be at least 1")
    # From Python as from the command line: an empty or repeated list is a mistake.
    for name, items in (("solvers", solvers), ("targets", [tuple(t) for t in targets])):
        if not items:
            raise ValueError(f"{name} must list at least one entry")
        _no_duplicates(list(items), name, str)
    if seed + runs - 1 > 2**64 - 1:
        raise ValueError(f"the seeds seed .. seed + runs - 1 must stay below 2**64 (seed {seed}, runs {runs})")
    check_planning(scenario, targets, solvers, planning_time, simulations)
    runs_dir = make_dir(out_dir / "runs", "evaluation directory")
    check_settings(out_dir / SETTINGS_FILE, any(runs_dir.glob("*.json")), _settings(scenario, targets, seed, planning_time, simulations))
    # Runs kept from an earlier evaluation, checked before anything flies.
    scenario_toml = scenario.to_toml()
    finished: dict[Path, dict] = {}
    todo = []
    for solver in solvers:
        for ti, target in enumerate(targets):
            for run in range(runs):
                path = runs_dir / f"{_run_key(solver, ti, run)}.json"
                if path.exists():
                    finished[path] = _read_run(path)
                else:
                    todo.append(MissionJob(str(path), scenario_toml, tuple(target), solver, seed + run, planning_time, simulations, log=run == 0))
    return EvaluationPlan(out_dir, runs_dir, list(solvers), [tuple(t) for t in targets], runs, finished, todo)


def fly_evaluations(plans: Sequence[EvaluationPlan], runner, on_run: Callable[[dict], None] | None = None) -> list[list[dict]]:
    """Flies the missions of every plan with ``runner`` (:func:`ubnav.engine.make_runner`), all
    at once, keeping each as it arrives; returns each plan's summary rows. Ctrl-C: the plans
    are summarised as they stand and the ``KeyboardInterrupt`` goes on.

    >>> import tempfile, ubnav
    >>> from ubnav.engine import ProcessPool
    >>> scenario = ubnav.load_scenario("paper-five-obstacles")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     plans = [plan_evaluation(scenario, solvers=["pomcp"], targets=[t], runs=1, out_dir=Path(d) / str(i), simulations=100) for i, t in enumerate([(5.0, 1.0, 0.15), (1.0, 3.0, 0.15)])]
    ...     [rows[0]["runs"] for rows in fly_evaluations(plans, ProcessPool(2))]
    [1, 1]
    """
    plan_of = {job.key: plan for plan in plans for job in plan.todo}
    if on_run:
        for plan in plans:
            for summary in plan.finished.values():
                on_run(summary)

    def arrived(job: MissionJob, result: MissionResult) -> None:
        summary = plan_of[job.key].keep(job, result)
        if on_run:
            on_run(summary)

    try:
        fly([job for plan in plans for job in plan.todo], runner, arrived)
    except KeyboardInterrupt:
        for plan in plans:
            plan.summarise(complete=False)
        raise
    return [plan.summarise(complete=True) for plan in plans]


def _write_summary(out_dir: Path, runs_dir: Path, solvers: Sequence[str], targets: Sequence[Target], runs: int, finished: dict[Path, dict], complete: bool) -> list[dict]:
    """Writes ``summary.json`` and ``summary.csv`` of the runs on disk: of ``solvers``, runs
    0 .. ``runs`` − 1 (all of them when ``complete``, else those finished), then the rows of
    other solvers whose runs of these targets an earlier evaluation left in ``runs_dir``."""

    def run_summary(path: Path) -> dict:
        return finished[path] if path in finished else _read_run(path)

    def summary_paths(solver: str, ti: int) -> list[Path]:
        paths = [runs_dir / f"{_run_key(solver, ti, r)}.json" for r in range(runs)]
        return paths if complete else [p for p in paths if p.exists()]

    rows = []
    for solver in [*solvers, *_other_solvers(runs_dir, solvers)]:
        for ti, target in enumerate(targets):
            paths = summary_paths(solver, ti) if solver in solvers else _runs_on_disk(runs_dir, solver, ti)
            if paths:
                rows.append(_summarise(solver, target, [run_summary(p) for p in paths]))
    write_text(out_dir / "summary.json", json.dumps(rows, indent=2), "evaluation summary")
    table = io.StringIO(newline="")
    w = csv.DictWriter(table, fieldnames=SUMMARY_FIELDS)
    w.writeheader()
    for row in rows:
        w.writerow(row | {"target": " ".join(f"{v:g}" for v in row["target"])})
    write_text(out_dir / "summary.csv", table.getvalue(), "evaluation summary")
    return rows


RUN_FILE = re.compile(r"^(?P<solver>.+)-target(?P<target>\d+)-run(?P<run>\d+)\.json$")


def _other_solvers(runs_dir: Path, solvers: Sequence[str]) -> list[str]:
    """Solvers with runs in ``runs_dir`` besides ``solvers`` (an earlier evaluation's)."""
    found = {m["solver"] for p in runs_dir.glob("*.json") if (m := RUN_FILE.match(p.name))}
    return sorted(found - set(solvers))


def _runs_on_disk(runs_dir: Path, solver: str, target_index: int) -> list[Path]:
    paths = [p for p in runs_dir.glob(f"{solver}-target{target_index}-run*.json") if (m := RUN_FILE.match(p.name)) and m["solver"] == solver]
    return sorted(paths, key=lambda p: int(RUN_FILE.match(p.name)["run"]))


def _mean_sd(values: list[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    mean = sum(values) / len(values)
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else 0.0
    return mean, sd


def _summarise(solver: str, target: Target, results: list[dict]) -> dict:
    n = len(results)
    rate = lambda outcome: sum(r["outcome"] == outcome for r in results) / n  # noqa: E731
    flight_mean, flight_sd = _mean_sd([r["flight_time"] for r in results if r["outcome"] == "detected"])
    return_mean, return_sd = _mean_sd([r["discounted_return"] for r in results])
    coverage, nees = _consistency(results)
    fixes = [r["tag_fixes"] for r in results if is_finite_number(r.get("tag_fixes"))]
    return {
        "solver": solver,
        "target": list(target),
        "runs": n,
        **{k.rate: rate(k.outcome) for k in SUMMARISED},
        "flight_time_mean": flight_mean,
        "flight_time_sd": flight_sd,
        "return_mean": return_mean,
        "return_stderr": return_sd / math.sqrt(n) if return_sd is not None else None,
        "tag_fixes_mean": sum(fixes) / len(fixes) if fixes else None,
        "tag_fix_rate": sum(f > 0 for f in fixes) / len(fixes) if fixes else None,
        "belief_coverage_95": coverage,
        "belief_nees_mean": nees,
    }
