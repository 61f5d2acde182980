"""The ``ubnav`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from rich.console import Console
from rich.table import Table
from rich.text import Text

from ubnav._core import ModelError, ScenarioError, UavModel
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ScenarioError, FileNotFoundError, ModelError) as e:
        errors.print(Text.assemble(("error: ", "bold red"), str(e)))
        return 2


if __name__ == "__main__":
    sys.exit(main())
