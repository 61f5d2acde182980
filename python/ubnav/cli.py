"""The ``ubnav`` command line."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from contextlib import contextmanager, nullcontext
from pathlib import Path

from rich.console import Console
from rich.table import Table
from rich.text import Text

from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from ubnav._core import MAX_IDENTIFY_REPEATS, MAX_THREADS, Error, UavModel, __version__, check_connection, scenario_routes, seconds_problem, solver_catalog
from ubnav.files import write_text
from ubnav.benchmarking import SOLVERS, run_bench, run_benchmark
from ubnav.engine import CampaignError
from ubnav.identify import LOOPS, as_toml, identify, identify_vehicle
from ubnav.missions import SUMMARY_FIELDS, evaluate, fly_logged, outcome_line, parse_solvers, parse_target, parse_targets
from ubnav.perception.commands import add_commands as add_perception_commands
from ubnav.perception.commands import cmd_calibrate, cmd_detect, live_cameras
from ubnav.scenarios import builtin_names, load_scenario, scenario_value

# Lines are not hard-wrapped at the console's width: piped into a log, where rich assumes 80
# columns, a one-line message stays one line.
console = Console(soft_wrap=True)
errors = Console(stderr=True, soft_wrap=True)



# The core takes seeds and simulation counts as u64, thread and step counts as usize.
U64_MAX = 2**64 - 1
USIZE_MAX = sys.maxsize * 2 + 1


def _whole_number(low: int, high: int, rule: str):
    """An argparse type: an integer in [low, high]; argparse names the option in its error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text}")
        return value

    return parse


SEED = _whole_number(0, U64_MAX, "a whole number from 0 to 2**64 - 1")
COUNT = _whole_number(1, U64_MAX, "a whole number from 1 to 2**64 - 1")
SIZE = _whole_number(1, USIZE_MAX, "a whole number from 1 to 2**64 - 1" if USIZE_MAX == U64_MAX else f"a whole number from 1 to {USIZE_MAX}")
PORT = _whole_number(1, 65535, "a port number from 1 to 65535")
THREADS = _whole_number(1, MAX_THREADS, f"a whole number from 1 to {MAX_THREADS}")
REPEATS = _whole_number(1, MAX_IDENTIFY_REPEATS, f"a whole number from 1 to {MAX_IDENTIFY_REPEATS}")


def _seconds(text: str) -> float:
    """An argparse type: a time in seconds the core accepts (positive, at most a day)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    problem = seconds_problem(value)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return value


def _exploration(text: str) -> float:
    """An argparse type: a UCB1 exploration constant (a finite number, at least 0)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number at least 0")
    return value


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _summary_table(summary: dict, targets: Sequence[Sequence[float]] | None = None) -> Table:
    """The model's summary; with ``targets``, one table for all of the scenario's targets."""
    title = summary["scenario"] if targets else f"{summary['scenario']} — target at {_fmt(summary['target_mean'])}"
    t = Table(title=Text(title), show_header=False)
    t.add_column("item", style="bold")
    t.add_column("value")
    t.add_row("flying region (m)", f"{_fmt(summary['region_min'])} .. {_fmt(summary['region_max'])}")
    t.add_row("obstacles / AR tags", f"{summary['obstacles']} / {summary['tags']}")
    t.add_row("start (m)", _fmt(summary["start"]))
    if targets:
        t.add_row("target locations (m)", ", ".join(_fmt(p) for p in targets))
    t.add_row("actions", ", ".join(summary["actions"]))
    t.add_row("action duration T_a (s)", f"{summary['action_duration']:g}")
    t.add_row("discount γ", f"{summary['discount']:g}")
    t.add_row("reward range", _fmt(summary["reward_range"]))
    w, h = summary["footprint_at_start"]
    t.add_row("camera footprint at start (m)", f"{w:.3f} × {h:.3f}")
    t.add_row("image grid (cols × rows)", "{} × {}".format(*summary["image_cells"]))
    return t


def _routes_table(routes: list[dict]) -> Table:
    t = Table(title="geodesic routes from the start (the planner's sphere)")
    for col in ("target", "route (m)", "straight (m)", "guide cells", "built in (ms)"):
        t.add_column(col)
    for r in routes:
        t.add_row(_fmt(r["target"]), f"{r['length']:.2f}", f"{r['straight']:.2f}", " × ".join(map(str, r["cells"])), f"{1000 * r['build_seconds']:.0f}")
    return t


def cmd_scenario_check(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.file)
    summaries = [UavModel(scenario, i).summary() for i in range(len(scenario.target_locations))]
    routes = scenario_routes(scenario)
    if args.json:
        print(json.dumps({"valid": True, "name": scenario.name, "models": summaries, "routes": [{k: v for k, v in r.items() if k != "points"} for r in routes]}, indent=2))
        return 0
    console.print(Text.assemble(("✓ ", "green"), f"{args.file}: valid scenario ", (scenario.name, "bold"), f" — {scenario.description}"))
    # The models differ only in the target prior's centre: one table lists the locations.
    console.print(_summary_table(summaries[0], scenario.target_locations))
    console.print(_routes_table(routes))
    return 0


def cmd_scenario_list(_args: argparse.Namespace) -> int:
    for name in builtin_names():
        console.print(name)
    return 0


def cmd_scenario_show(args: argparse.Namespace) -> int:
    print(load_scenario(args.file).to_toml(), end="")
    return 0


def cmd_scenario_draw(args: argparse.Namespace) -> int:
    from ubnav.report.draw import draw_scenario

    out = draw_scenario(load_scenario(args.file), Path(args.out) if args.out else None)
    console.print(Text(f"scenario drawing: {out}"))
    return 0


DEMO_SCENARIO = "paper-five-obstacles"
DEMO_TARGET = (5.0, 6.0, 0.15)  # Table 3's five-obstacle row


def _budget(args: argparse.Namespace) -> dict:
    return {"planning_time": args.planning_time, "simulations": args.simulations}


def cmd_run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    # An empty --target or --vehicle is a mistake, not the default.
    target = parse_target(args.target) if args.target is not None else scenario.target_locations[0]
    # A real vehicle always flies in real time.
    clock = {} if args.vehicle is not None else {"realtime": args.realtime}
    if (args.front_camera or args.down_camera) and args.vehicle is None:
        raise ValueError("--front-camera and --down-camera are a real vehicle's cameras (with --vehicle); a simulated mission renders its own with sensors.camera = \"rendered\"")
    cameras = live_cameras(scenario, args.front_camera, args.down_camera)
    seen = {"camera": cameras} if cameras is not None else {}
    try:
        with _flight_progress(scenario) as on_step:
            record, path = fly_logged(scenario, target, Path(args.out), vehicle=args.vehicle, **_live(args), on_step=on_step, solver=args.solver, seed=args.seed, threads=args.threads, **clock, **seen, **_budget(args))
    finally:
        if cameras is not None:
            cameras.close()
    _print_mission(record, path)
    if _interrupted(record, path):
        return 130
    _report(args, path, scenario)
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    if len(args.scenario) > 1 or Path(args.scenario[0]).is_dir():
        return _eval_suite(args)
    scenario = load_scenario(args.scenario[0])
    targets = parse_targets(args.targets) if args.targets is not None else scenario.target_locations
    solvers = parse_solvers(args.solvers, SOLVERS)
    total = len(solvers) * len(targets) * args.runs
    with _mission_progress(scenario.name) as (start, on_run):
        start(total)
        rows = evaluate(scenario, solvers=solvers, targets=targets, runs=args.runs, out_dir=Path(args.out), jobs=args.jobs, ray=args.ray, seed=args.seed, on_run=on_run, **_budget(args))
    console.print(_results_table(f"{scenario.name}: {args.runs} runs per solver and target", rows))
    console.print(Text(f"summary: {Path(args.out) / 'summary.json'}, {Path(args.out) / 'summary.csv'}"))
    _report(args, Path(args.out), scenario)
    return 0


def _eval_suite(args: argparse.Namespace) -> int:
    """`ubnav eval` over a directory or list of scenarios: one table."""
    from ubnav.suite import evaluate_suite

    if args.targets is not None:
        raise ValueError("--targets is for one scenario: a suite flies each scenario's own target locations")
    solvers = parse_solvers(args.solvers, SOLVERS)
    with Progress(console=errors, disable=not errors.is_terminal) as progress:

        def on_scenario(scenario, total):
            task = progress.add_task(f"{scenario.name}: {total} missions", total=total)
            return lambda _summary: progress.advance(task)

        rows, groups = evaluate_suite(args.scenario, solvers=solvers, runs=args.runs, out_dir=Path(args.out), on_scenario=on_scenario, jobs=args.jobs, ray=args.ray, seed=args.seed, **_budget(args))
    t = Table(title=Text(f"{len(rows) // len(solvers)} scenarios, {args.runs} runs per solver and target"))
    for col in ("group", "scenario", "solver", "missions", "success", "collision", "timeout", "flight time (s, median)", "flight time / route time (median)"):
        t.add_column(col)
    for i, r in enumerate([*rows, *groups]):
        if i == len(rows):
            t.add_section()
        median = lambda v, f: format(v, f) if v is not None else "—"  # noqa: E731
        t.add_row(r["group"], r["scenario"], r["solver"], str(r["missions"]), f"{r['success_rate']:.0%}", f"{r['collision_rate']:.0%}", f"{r['timeout_rate']:.0%}", median(r["flight_time_median"], ".1f"), median(r["route_ratio_median"], ".2f"))
    console.print(t)
    console.print(Text(f"summary: {Path(args.out) / 'suite.json'}, {Path(args.out) / 'suite.csv'}; each scenario's evaluation in {Path(args.out)}/NAME/"))
    return 0


def cmd_scenario_generate(args: argparse.Namespace) -> int:
    from ubnav.layouts import generate

    try:
        size = tuple(float(v) for v in args.size.split(","))
    except ValueError:
        raise ValueError(f"--size must be three lengths X,Y,Z in metres, not {args.size!r}") from None
    command = f"ubnav scenario generate --layout {args.layout} --size {args.size} --seed {args.seed} --targets {args.targets}" + (" --tags" if args.tags else "")
    text = generate(args.layout, size, args.seed, args.targets, args.tags, command)
    write_text(Path(args.out), text, "scenario file")
    console.print(Text(f"scenario: {args.out}"))
    return 0


def _results_table(title: str, rows: Sequence[dict], parameters: Sequence[str] = ()) -> Table:
    """Evaluation summary rows as a table; with ``parameters``, a column for each first."""
    t = Table(title=Text(title))
    for col in (*parameters, "solver", "target", "success", "collision", "out", "timeout", "flight time (s, mean ± SD)", "return (mean ± s.e.)", "tag fixes", "coverage 95%", "NEES"):
        t.add_column(col)
    for r in rows:
        ft = f"{r['flight_time_mean']:.1f} ± {r['flight_time_sd']:.1f}" if _present(r["flight_time_mean"]) else "—"
        target = r["target"] if isinstance(r["target"], str) else _fmt(r["target"])
        fixes = f"{r['tag_fix_rate']:.0%} of runs" if _present(r.get("tag_fix_rate")) else "—"
        cover = f"{r['belief_coverage_95']:.0%}" if _present(r.get("belief_coverage_95")) else "—"
        nees = f"{r['belief_nees_mean']:.2f}" if _present(r.get("belief_nees_mean")) else "—"
        t.add_row(*(f"{r[p]:g}" if isinstance(r[p], float) else str(r[p]) for p in parameters), r["solver"], target, f"{r['success_rate']:.0%}", f"{r['collision_rate']:.0%}", f"{r['out_of_region_rate']:.0%}", f"{r['timeout_rate']:.0%}", ft, f"{r['return_mean']:.1f} ± {r['return_stderr']:.1f}", fixes, cover, nees)
    return t


def _present(value) -> bool:
    """Not None, nor a table's missing value (NaN)."""
    return value is not None and value == value


def cmd_sweep(args: argparse.Namespace) -> int:
    from ubnav.campaigns import sweep

    scenario = load_scenario(args.scenario)
    targets = parse_targets(args.targets) if args.targets is not None else scenario.target_locations
    solvers = parse_solvers(args.solvers, SOLVERS)
    out = Path(args.out)
    with _mission_progress(f"{scenario.name} sweep") as (start, on_run):
        table = sweep(scenario, args.set, solvers=solvers, targets=targets, runs=args.runs, out_dir=out, jobs=args.jobs, ray=args.ray, seed=args.seed, on_start=start, on_run=on_run, **_budget(args))
    parameters = [c for c in table.columns if c not in ("cell", *SUMMARY_FIELDS)]
    console.print(_results_table(f"{scenario.name}: {args.runs} runs per cell, solver and target", table.to_dict("records"), parameters))
    console.print(Text(f"results: {out / 'sweep.csv'}, {out / 'sweep.parquet'}"))
    if not args.no_report:
        _print_sweep_report(out)
    return 0


def _print_sweep_report(sweep_dir: Path, out_dir=None) -> int:
    from ubnav.report.sweep import sweep_report

    report = sweep_report(sweep_dir, out_dir)
    console.print(Text(report.recommendation))
    console.print(Text(f"report: {report.page} ({len(report.figures)} figures)"))
    return 0


@contextmanager
def _mission_progress(title: str):
    """A progress bar on stderr for a campaign: missions done / total, the success rate so far
    and the estimated time left. Yields ``start(total)`` and ``on_run(run_summary)``."""
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("missions, {task.fields[success]}"), TimeElapsedColumn(), TextColumn("elapsed,"), TimeRemainingColumn(), TextColumn("left"))
    with Progress(*columns, console=errors, disable=not errors.is_terminal) as progress:
        task = progress.add_task(title, total=None, success="success so far —")
        counts = {"runs": 0, "detected": 0}

        def on_run(summary: dict) -> None:
            counts["runs"] += 1
            counts["detected"] += summary["outcome"] == "detected"
            progress.update(task, advance=1, success=f"success so far {counts['detected'] / counts['runs']:.0%}")

        yield (lambda total: progress.update(task, total=total)), on_run


def cmd_demo(args: argparse.Namespace) -> int:
    console.rule("ubnav demo: the paper's five-obstacle scenario, POMCP, target at (5.0, 6.0, 0.15)")
    scenario = load_scenario(DEMO_SCENARIO)
    console.print(_summary_table(UavModel(scenario, DEMO_TARGET).summary(), scenario.target_locations))
    with _flight_progress(scenario) as on_step:
        record, path = fly_logged(scenario, DEMO_TARGET, Path(args.out), **_live(args), on_step=on_step, solver="pomcp", seed=args.seed)
    _print_mission(record, path)
    if _interrupted(record, path):
        return 130
    _report(args, path, scenario)
    return 0 if record["outcome"] == "detected" else 1


@contextmanager
def _flight_progress(scenario):
    """A bar on stderr while a mission flies: its flight time against the scenario's time limit
    (a mission ends at the latest there), the actions flown so far and the last one."""
    limit = scenario_value(scenario, "runtime.time_limit")
    columns = (SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed:.0f} of at most {task.total:.0f} s flown"), TimeElapsedColumn())
    with Progress(*columns, console=errors, transient=True, disable=not errors.is_terminal) as progress:
        task = progress.add_task("flying: taking off", total=limit)

        def on_step(step: dict) -> None:
            progress.update(task, completed=min(step["time"], limit), description=f"flying: {step['index'] + 1} actions, the last {step['action_name']}")

        yield on_step


def _interrupted(record: dict, path: Path) -> bool:
    """Whether Ctrl-C ended the mission (its record and flight log are complete: `ubnav report`
    makes the report), said on stderr."""
    if record["outcome"] != "aborted":
        return False
    errors.print(Text(f"interrupted: the mission record is kept (ubnav report {path.parent})"))
    return True


def _live(args: argparse.Namespace) -> dict:
    """The live-view options of run and demo for :func:`fly_logged`."""
    return {"live_port": args.live_port if args.live else None, "on_live": _await_viewer}


def _await_viewer(log) -> None:
    console.print(Text(f"live view: open Foxglove and connect to {log.live_url}; take-off when it subscribes (Ctrl-C to stop)"))
    log.wait_for_viewer()


def _print_mission(record: dict, path: Path) -> None:
    console.print(Text(outcome_line(record)))
    console.print(Text(f"mission record: {path}, flight log: {path.with_name('mission.mcap')}"))
    for e in record["events"]:
        if e["kind"] == "observer_error":
            errors.print(Text.assemble(("warning: ", "bold yellow"), f"the flight log stops early: {e['detail']}"))


def _add_live(p: argparse.ArgumentParser) -> None:
    p.add_argument("--live", action="store_true", help="serve a live view to Foxglove on 127.0.0.1 (waits for a client before take-off)")
    p.add_argument("--live-port", type=PORT, default=8765, metavar="N", help="the live view's WebSocket port (default 8765)")


def _report(args: argparse.Namespace, out: Path, scenario=None) -> None:
    """The report at the end of run, eval and demo (``--no-report`` skips it)."""
    if getattr(args, "no_report", False):
        return
    from ubnav.report import make_report

    with errors.status("writing the report (figures, animation, HTML page)", spinner="dots") if errors.is_terminal else nullcontext():
        report = make_report(out, scenario=scenario)
    _print_report(report)


def _print_report(report) -> None:
    for warning in report.warnings:
        errors.print(Text.assemble(("warning: ", "bold yellow"), warning))
    console.print(Text(str(report)))


def cmd_report(args: argparse.Namespace) -> int:
    from ubnav.campaigns import SWEEP_FILE
    from ubnav.report import make_report

    if (Path(args.path) / SWEEP_FILE).exists():
        return _print_sweep_report(Path(args.path), args.out)
    _print_report(make_report(args.path, scenario=args.scenario, out_dir=args.out, animation=args.animation))
    return 0


def _add_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-report", action="store_true", help="do not write the report (figures, animation, HTML) into DIR/report/")


def cmd_export(args: argparse.Namespace) -> int:
    from ubnav.logs.rosbag import export_rosbag2

    out = export_rosbag2(Path(args.mission), Path(args.out) if args.out else None)
    console.print(Text(f"ROS 2 bag: {out} (replay with `ros2 bag play {out}`)"))
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if args.vehicle is not None:
        if args.log is not None:
            raise ValueError("give either --vehicle or --log, not both")
        check_connection(args.vehicle)
        repeats = 1 if args.repeats is None else args.repeats
        identified = identify_vehicle(scenario, args.vehicle, Path(args.logs) if args.logs else None, repeats=repeats)
        if identified["unrested"]:
            errors.print(Text.assemble(("warning: ", "bold yellow"), f"the vehicle was not at rest within 4 s before the steps {', '.join(identified['unrested'])}: their responses start from a moving vehicle"))
        text = as_toml(identified["step_response"], identified["noise"], heading_flown=identified["heading_identified"], repeats=repeats)
    else:
        for option, value in (("--repeats", args.repeats), ("--logs", args.logs)):
            if value is not None:
                raise ValueError(f"{option} needs --vehicle: it is about the manoeuvres flown on a vehicle")
        text = as_toml(identify(scenario, Path(args.log) if args.log else None, args.loop))
    if args.out:
        write_text(Path(args.out), text, "step-response tables")
        console.print(Text(f"step-response tables written to {args.out}"))
    else:
        print(text, end="")
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    if args.planning_time is None and args.simulations is None and not args.problem.startswith("uav:"):
        raise ValueError("give --planning-time S or --simulations N (a uav: problem plans with its scenario's planning time by default)")
    with Progress(console=errors, transient=True, disable=args.json or not errors.is_terminal) as progress:
        task = progress.add_task(f"{args.problem} ({args.solver})", total=args.runs)
        summary = run_benchmark(
            args.problem,
            solver=args.solver,
            runs=args.runs,
            seed=args.seed,
            planning_time=args.planning_time,
            simulations=args.simulations,
            threads=args.threads,
            knowledge=args.knowledge,
            leaf=args.leaf,
            exploration=args.exploration,
            max_steps=args.max_steps,
            on_episode=lambda _e: progress.advance(task),
        )
    if args.json:
        print(json.dumps(summary.as_dict()))
    else:
        console.print(
            f"{summary.problem} {summary.solver} ({summary.knowledge or 'default knowledge'}{', ' + summary.leaf + ' leaves' if summary.leaf else ''}): discounted return "
            f"{summary.mean:.2f} ± {summary.stderr:.2f} over {summary.runs} runs, "
            f"{summary.mean_steps:.1f} steps, {summary.simulations_per_step:.0f} simulations/step",
            highlight=False,
        )
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    rows = run_bench(seconds=args.seconds)
    if args.json:
        print(json.dumps(rows))
        return 0
    t = Table(title="ubnav bench")
    for col in ("solver", "problem", "threads", "simulations/s", "model steps/s", "preferred actions/s", "bytes/entry"):
        t.add_column(col)
    for r in rows:
        sims = f"{r['simulations_per_second']:,.0f}" if r["solver"] != "model" else "—"
        memory = f"{r['bytes_per_entry']:.1f}" if r["bytes_per_entry"] is not None else "—"
        preferred = f"{r['preferred_actions_per_second']:,.0f}" if "preferred_actions_per_second" in r else "—"
        t.add_row(r["solver"], r["problem"], str(r["threads"]), sims, f"{r['model_steps_per_second']:,.0f}", preferred, memory)
    console.print(t)
    return 0


def _add_campaign(p: argparse.ArgumentParser, out: str) -> None:
    """The options eval and sweep share: what to fly, how often, where and on what."""
    p.add_argument("--solvers", "--solver", dest="solvers", default="pomcp", metavar="NAMES", help=f"comma-separated, from {','.join(SOLVERS)} (default pomcp); --solver is the same option")
    p.add_argument("--targets", metavar="X,Y,Z;...", help="default: the scenario's target locations")
    p.add_argument("--runs", type=SIZE, default=100, help="missions per solver and target (seeds SEED .. SEED + N - 1)")
    _add_budget(p)
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--jobs", type=SIZE, default=1, help="missions flown in parallel: local worker processes (with --ray local: the local Ray instance's workers)")
    p.add_argument("--ray", metavar="ADDRESS", help="fly each mission as a task on the Ray cluster at ADDRESS, or 'local' to start a Ray instance here (bound to 127.0.0.1) with --jobs workers; needs pip install \".[ray]\"")
    p.add_argument("--out", default=out, metavar="DIR")
    _add_report(p)


def _add_solver(p: argparse.ArgumentParser) -> None:
    # Spelt as eval's --solvers too: the commands take the same option name either way.
    p.add_argument("--solver", "--solvers", dest="solver", default="pomcp", choices=SOLVERS, help=_solver_help() + "; --solvers is the same option")


def _add_budget(p: argparse.ArgumentParser) -> None:
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--planning-time", type=_seconds, metavar="S", help="planning time per step (s, at most a day); default: the scenario's")
    budget.add_argument("--simulations", type=COUNT, metavar="N", help="simulations per step (reproducible runs)")


def _solver_help() -> str:
    """The registered solvers, one line each, from the core's list."""
    return "; ".join(f"{s['name']}: {s['summary']}" for s in solver_catalog())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ubnav", description="UAV navigation under uncertainty with on-line POMDP planning.")
    parser.add_argument("--version", action="version", version=f"ubnav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    scenario = sub.add_parser("scenario", help="validate, list and show scenario files")
    ssub = scenario.add_subparsers(dest="scenario_command", metavar="SUBCOMMAND", required=True)
    check = ssub.add_parser("check", help="validate a scenario file (or built-in name) and print its summary")
    check.add_argument("file", help="scenario file, or the name of a built-in scenario")
    check.add_argument("--json", action="store_true", help="print the summary as JSON")
    check.set_defaults(run=cmd_scenario_check)
    ssub.add_parser("list", help="list the built-in scenarios").set_defaults(run=cmd_scenario_list)
    gen = ssub.add_parser("generate", help="write a generated layout (shelves, maze, forest of poles, rooms with doors) whose targets all need a way round obstacles; same seed, same file")
    gen.add_argument("--layout", required=True, choices=["shelves", "maze", "forest", "rooms"])
    gen.add_argument("--size", required=True, metavar="X,Y,Z", help="the flying region (m), at least 3,4,1.5")
    gen.add_argument("--seed", type=SEED, default=0)
    gen.add_argument("--targets", type=SIZE, default=3, help="target locations (default 3)")
    gen.add_argument("--tags", action="store_true", help="AR tags beside the doors (rooms only)")
    gen.add_argument("--out", required=True, metavar="FILE")
    gen.set_defaults(run=cmd_scenario_generate)
    show = ssub.add_parser("show", help="print a scenario as TOML with every default filled in")
    show.add_argument("file", help="scenario file, or the name of a built-in scenario")
    show.set_defaults(run=cmd_scenario_show)
    draw = ssub.add_parser("draw", help="draw a scenario before flying it: room, obstacles, AR tags, start and target priors (PNG or HTML)")
    draw.add_argument("file", help="scenario file, or the name of a built-in scenario")
    draw.add_argument("--out", metavar="FILE", help="FILE.png, or FILE.html (a page with the drawing and the scenario's TOML); default: NAME.png in the current directory")
    draw.set_defaults(run=cmd_scenario_draw)

    run = sub.add_parser("run", help="fly one mission (simulated, or a real vehicle with --vehicle) and write DIR/mission.json and DIR/mission.mcap")
    run.add_argument("scenario", help="scenario file, or the name of a built-in scenario")
    _add_solver(run)
    run.add_argument("--target", metavar="X,Y,Z", help="the true target (and the prior's centre); default: the scenario's first target location")
    run.add_argument("--vehicle", metavar="CONNECTION", help="fly a MAVLink vehicle in real time instead of the simulator: udp:HOST:PORT (listen), udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE:BAUD (docs/vehicles.md)")
    run.add_argument("--front-camera", metavar="SOURCE", help="with --vehicle: read the AR tags from this camera (a device number, a video file, a folder of images or BAG:/TOPIC; docs/perception.md) instead of LANDING_TARGET messages")
    run.add_argument("--down-camera", metavar="SOURCE", help="with --vehicle: look for the target in this camera's images")
    run.add_argument("--seed", type=SEED, default=0)
    _add_budget(run)
    run.add_argument("--threads", type=THREADS, default=1)
    run.add_argument("--realtime", action="store_true", help="pace the flight by the wall clock (default: lock-step simulated time)")
    run.add_argument("--out", default="out/run", metavar="DIR")
    _add_live(run)
    _add_report(run)
    run.set_defaults(run=cmd_run)

    add_perception_commands(sub)
    for name, command in (("calibrate", cmd_calibrate), ("detect", cmd_detect)):
        sub.choices[name].set_defaults(run=lambda args, command=command: command(args, console))

    ev = sub.add_parser("eval", help="Monte Carlo evaluation over targets and solvers (summary.json, summary.csv; resumable with the same settings)")
    ev.add_argument("scenario", nargs="+", help="scenario file, or the name of a built-in scenario; several, or a directory of them, evaluates each (its own targets) and prints one table (OUT/suite.json, OUT/suite.csv)")
    _add_campaign(ev, "out/eval")
    ev.set_defaults(run=cmd_eval)

    sw = sub.add_parser("sweep", help="a parameter study: one evaluation per cell of a grid of scenario settings (sweep.csv, sweep.parquet, a report with the recommended setting; resumable with the same settings)")
    sw.add_argument("scenario", help="scenario file, or the name of a built-in scenario")
    sw.add_argument("--set", action="append", required=True, metavar="KEY=V1,V2,...", help="a scenario key (dotted path, e.g. rewards.discount; KEY1+KEY2 sets both) and its values, or KEY=START:STOP:STEP (the stop included); repeat for a grid (every combination)")
    _add_campaign(sw, "out/sweep")
    sw.set_defaults(run=cmd_sweep)

    ident = sub.add_parser("identify", help="measure the closed-loop step responses and print the [step_response] tables")
    ident.add_argument("scenario", help="scenario file, or the name of a built-in scenario")
    ident.add_argument("--log", metavar="CSV", help="a flight log (columns time,reference,measured) of one step; default: the built-in simulator")
    ident.add_argument("--loop", choices=LOOPS, help="which loop the log's step is on (with --log)")
    ident.add_argument("--vehicle", metavar="CONNECTION", help="fly the step-response manoeuvres on a MAVLink vehicle (as `ubnav run --vehicle`) and measure its tables and hover noise")
    ident.add_argument("--logs", metavar="DIR", help="with --vehicle: write each step's log to DIR/STEP.csv")
    ident.add_argument("--repeats", type=REPEATS, metavar="N", help="with --vehicle: fly the manoeuvres N times, each table the mean of all its loop's steps (for a vehicle whose single steps scatter; default 1)")
    ident.add_argument("--out", metavar="FILE", help="write the tables to FILE instead of printing them")
    ident.set_defaults(run=cmd_identify)

    demo = sub.add_parser("demo", help="the main job: one simulated mission of the paper's five-obstacle scenario")
    demo.add_argument("--seed", type=SEED, default=0)
    demo.add_argument("--out", default="out/demo", metavar="DIR")
    _add_live(demo)
    _add_report(demo)
    demo.set_defaults(run=cmd_demo)

    rep = sub.add_parser("report", help="figures, animation, tables and an interactive HTML page of a mission or an evaluation; the figures, tables and recommended setting of a sweep")
    rep.add_argument("path", metavar="MISSION_EVAL_OR_SWEEP_DIR", help="a mission.json, the directory holding one, an evaluation directory (summary.json, runs/) or a sweep directory (sweep.json, sweep.parquet)")
    rep.add_argument("--scenario", metavar="FILE", help="the scenario file the missions flew: the records keep the scenario as flown and the report draws that one, warning when FILE differs (needed only for records made before ubnav kept it, of a scenario that is not built in)")
    rep.add_argument("--out", metavar="DIR", help="where to write the report; default: PATH/report/")
    rep.add_argument("--animation", default="gif", choices=["gif", "mp4", "none"], help="mp4 needs ffmpeg on PATH")
    rep.set_defaults(run=cmd_report)

    ex = sub.add_parser("export", help="a mission record as a ROS 2 bag (docs/logs.md lists the topics)")
    ex.add_argument("--rosbag2", dest="mission", metavar="MISSION_DIR", required=True, help="the directory holding mission.json, or a mission record file")
    ex.add_argument("--out", metavar="DIR", help="the bag directory to create; default: mission.rosbag2 beside the record")
    ex.set_defaults(run=cmd_export)

    bm = sub.add_parser("benchmark", help="mean discounted return of a solver on a problem (tiger, rocksample-N-K, tag, uav:SCENARIO[#T]); a UAV problem plans with its scenario's [planner] settings unless told otherwise, the others need --planning-time or --simulations")
    bm.add_argument("problem")
    _add_solver(bm)
    _add_budget(bm)
    bm.add_argument("--runs", type=SIZE, default=20)
    bm.add_argument("--seed", type=SEED, default=0)
    bm.add_argument("--threads", type=THREADS, default=1)
    bm.add_argument("--knowledge", choices=["legal", "smart"], help="legal: uniform random legal rollouts; smart: the model's preferred actions in rollouts and as tree priors; default: a UAV problem's scenario [planner] settings, else legal")
    leaf_defaults = ", ".join(f"{s['name']} {s['leaf']}" for s in solver_catalog())
    bm.add_argument("--leaf", choices=["rollout", "heuristic"], help=f"how new leaves are valued: a rollout, or the model's heuristic value (RockSample, Tag: the fully observed MDP's); default: a UAV problem's scenario [planner] settings, else the solver's ({leaf_defaults})")
    bm.add_argument("--exploration", type=_exploration, metavar="C", help="the UCB1 exploration constant c; default: the problem's reward range r_max - r_min")
    bm.add_argument("--max-steps", type=SIZE, default=200, help="steps per episode before it is cut off (at least 1)")
    bm.add_argument("--json", action="store_true")
    bm.set_defaults(run=cmd_benchmark)

    bn = sub.add_parser("bench", help="simulations and model steps per second on RockSample(7,8), Tag and the UAV problem")
    bn.add_argument("--seconds", type=_seconds, default=1.0, help="search time per measurement (s, at most a day)")
    bn.add_argument("--json", action="store_true")
    bn.set_defaults(run=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code = args.run(args)
        # Inside the try: a reader that has gone shows up on this flush at the latest.
        sys.stdout.flush()
        return code
    except (Error, FileNotFoundError, ValueError, CampaignError) as e:
        errors.print(Text.assemble(("error: ", "bold red"), str(e)))
        return 2
    except KeyboardInterrupt as e:
        # An interruption the program explains (what it did with the vehicle, where the logs
        # went) says so; a bare Ctrl-C has nothing to add.
        said = f": {e}" if str(e) else ""
        resume = f" (the finished runs are kept and summarised: `ubnav report {args.out}` reports them, the same command resumes)" if args.command in ("eval", "sweep") else ""
        errors.print(Text(f"interrupted{said}{resume}"))
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        return 141


def _quiet_stdout() -> None:
    """The reader of our output (``| head``) has gone: stop quietly, as command-line tools do.
    Standard output goes to /dev/null so that the interpreter's last flush does not fail too."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
