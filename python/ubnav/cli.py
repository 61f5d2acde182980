"""The ``ubnav`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from rich.console import Console
from rich.table import Table
from rich.text import Text

from rich.progress import Progress

from ubnav._core import ModelError, ScenarioError, UavModel
from ubnav.benchmarking import SOLVERS, run_bench, run_benchmark
from ubnav.scenarios import builtin_names, load_scenario

console = Console()
errors = Console(stderr=True)

PAPER_SCENARIOS = ("paper-five-obstacles", "paper-four-obstacles-tags")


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


def cmd_scenario_check(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.file)
    summaries = [UavModel(scenario, i).summary() for i in range(len(scenario.target_locations))]
    if args.json:
        print(json.dumps({"valid": True, "name": scenario.name, "models": summaries}, indent=2))
        return 0
    console.print(Text.assemble(("✓ ", "green"), f"{args.file}: valid scenario ", (scenario.name, "bold"), f" — {scenario.description}"))
    for summary in summaries:
        console.print(_summary_table(summary))
    return 0


def cmd_scenario_list(_args: argparse.Namespace) -> int:
    for name in builtin_names():
        console.print(name)
    return 0


def cmd_scenario_show(args: argparse.Namespace) -> int:
    print(load_scenario(args.file).to_toml(), end="")
    return 0


def cmd_demo(_args: argparse.Namespace) -> int:
    console.rule("ubnav demo: the paper's scenarios")
    for name in PAPER_SCENARIOS:
        scenario = load_scenario(name)
        console.print(_summary_table(UavModel(scenario, 0).summary(), scenario.target_locations))
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    if args.planning_time is None and args.simulations is None:
        raise ValueError("give --planning-time S or --simulations N")
    with Progress(console=errors, transient=True, disable=args.json) as progress:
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
            max_steps=args.max_steps,
            on_episode=lambda _e: progress.advance(task),
        )
    if args.json:
        print(json.dumps(summary.as_dict()))
    else:
        console.print(
            f"{summary.problem} {summary.solver} ({summary.knowledge}): discounted return "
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
    for col in ("solver", "problem", "threads", "simulations/s", "model steps/s"):
        t.add_column(col)
    for r in rows:
        sims = f"{r['simulations_per_second']:,.0f}" if r["solver"] != "model" else "—"
        t.add_row(r["solver"], r["problem"], str(r["threads"]), sims, f"{r['model_steps_per_second']:,.0f}")
    console.print(t)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ubnav", description="UAV navigation under uncertainty with on-line POMDP planning.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    scenario = sub.add_parser("scenario", help="validate, list and show scenario files")
    ssub = scenario.add_subparsers(dest="scenario_command", metavar="SUBCOMMAND", required=True)
    check = ssub.add_parser("check", help="validate a scenario file (or built-in name) and print its summary")
    check.add_argument("file", help="scenario file, or the name of a built-in scenario")
    check.add_argument("--json", action="store_true", help="print the summary as JSON")
    check.set_defaults(run=cmd_scenario_check)
    ssub.add_parser("list", help="list the built-in scenarios").set_defaults(run=cmd_scenario_list)
    show = ssub.add_parser("show", help="print a scenario as TOML with every default filled in")
    show.add_argument("file", help="scenario file, or the name of a built-in scenario")
    show.set_defaults(run=cmd_scenario_show)

    sub.add_parser("demo", help="the main job: the paper's scenarios").set_defaults(run=cmd_demo)

    bm = sub.add_parser("benchmark", help="mean discounted return of a solver on a problem (tiger, rocksample-N-K, tag, uav:SCENARIO[#T])")
    bm.add_argument("problem")
    bm.add_argument("--solver", default="pomcp", choices=SOLVERS)
    budget = bm.add_mutually_exclusive_group()
    budget.add_argument("--planning-time", type=float, metavar="S", help="planning time per step (s)")
    budget.add_argument("--simulations", type=int, metavar="N", help="simulations per step")
    bm.add_argument("--runs", type=int, default=20)
    bm.add_argument("--seed", type=int, default=0)
    bm.add_argument("--threads", type=int, default=1)
    bm.add_argument("--knowledge", default="legal", choices=["legal", "smart"], help="legal: uniform random legal rollouts; smart: the model's preferred actions in rollouts and as tree priors")
    bm.add_argument("--max-steps", type=int, default=200)
    bm.add_argument("--json", action="store_true")
    bm.set_defaults(run=cmd_benchmark)

    bn = sub.add_parser("bench", help="simulations and model steps per second on RockSample(7,8), Tag and the UAV problem")
    bn.add_argument("--seconds", type=float, default=1.0, help="search time per measurement")
    bn.add_argument("--json", action="store_true")
    bn.set_defaults(run=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ScenarioError, FileNotFoundError, ModelError, ValueError) as e:
        errors.print(Text.assemble(("error: ", "bold red"), str(e)))
        return 2


if __name__ == "__main__":
    sys.exit(main())
