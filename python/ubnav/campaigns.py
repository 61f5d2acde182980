"""Parameter studies (`ubnav sweep`): one evaluation per cell of a grid of scenario settings.

Each ``--set KEY=V1,V2,...`` (or ``KEY=START:STOP:STEP``, the stop included) names a scenario key
by its dotted path (``rewards.discount``; list entries by number, ``obstacles.0.max``) and its
values; ``KEY1+KEY2=...`` gives several keys the same value (the collision and out-of-region
penalties together). The grid is the cartesian product of every ``--set``; each cell is an
evaluation (:func:`ubnav.missions.evaluate`) with the same seeds, in ``DIR/cells/cell-NNN``, all
flown by one engine (:mod:`ubnav.engine`). The results, one row per cell × solver × target with
the parameter columns and every evaluation summary column, are ``DIR/sweep.csv`` and
``DIR/sweep.parquet``.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import tomli_w

from ubnav._core import Scenario, ScenarioError
from ubnav.engine import make_runner
from ubnav.files import make_dir, read_json, write_text
from ubnav.missions import SUMMARY_FIELDS, Target, check_planning, check_settings, fly_evaluations, plan_evaluation
from ubnav.scenarios import load_scenario, tomllib

SWEEP_FILE = "sweep.json"


@dataclass(frozen=True)
class Parameter:
    """One ``--set``: the text as given, the keys it sets and their values.

    >>> Parameter("rewards.move=-2,-5", ("rewards.move",), (-2, -5)).values
    (-2, -5)
    """

    spec: str
    keys: tuple[str, ...]
    values: tuple

    @property
    def name(self) -> str:
        """The parameter's column in the results: its keys joined by ``+``.

        >>> parse_set("rewards.collision+rewards.out_of_region=-70").name
        'rewards.collision+rewards.out_of_region'
        """
        return "+".join(self.keys)


def parse_set(text: str) -> Parameter:
    """``KEY=V1,V2,...`` or ``KEY=START:STOP:STEP`` → a :class:`Parameter`; values are TOML
    values (numbers, ``true``, quoted or bare strings). Raises ValueError naming the --set.

    >>> parse_set("rewards.discount=0.95:0.97:0.01").values
    (0.95, 0.96, 0.97)
    >>> parse_set("rewards.collision+rewards.out_of_region=-10,-70").keys
    ('rewards.collision', 'rewards.out_of_region')
    """
    key_text, sep, values_text = text.partition("=")
    if not sep or not key_text.strip():
        raise ValueError(f"--set {text!r}: give KEY=V1,V2,... or KEY=START:STOP:STEP")
    keys = tuple(k.strip() for k in key_text.split("+"))
    if not all(keys) or any(not all(part.strip() for part in k.split(".")) for k in keys):
        raise ValueError(f"--set {text!r}: {key_text!r} is not a dotted scenario key (e.g. rewards.discount)")
    if len(set(keys)) != len(keys):
        raise ValueError(f"--set {text!r} names a key twice")
    is_range = ":" in values_text and len(_split_values(values_text)) == 1 and not values_text.strip().startswith(("[", "{", '"', "'"))
    values = _range(text, values_text) if is_range else _list(text, values_text)
    if len(set(map(json.dumps, values))) != len(values):
        raise ValueError(f"--set {text!r} gives a value twice")
    return Parameter(text, keys, tuple(values))


def _list(spec: str, text: str) -> list:
    entries = [e.strip() for e in _split_values(text)]
    if not all(entries):
        raise ValueError(f"--set {spec!r}: an empty value (values are separated by commas)")
    return [_value(e) for e in entries]


def _split_values(text: str) -> list[str]:
    """Splits at the commas outside brackets and quotes: ``[1, 2],[3, 4]`` is two values."""
    entries, depth, quote, current = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            entries.append(current)
            current = ""
            continue
        current += ch
    return [*entries, current]


def _value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string


def _range(spec: str, text: str) -> list:
    parts = text.split(":")
    try:
        start, stop, step = (Decimal(p.strip()) for p in parts) if len(parts) == 3 else (None,) * 3
    except InvalidOperation:
        start = None
    if start is None:
        raise ValueError(f"--set {spec!r}: a range is START:STOP:STEP with three numbers")
    if step <= 0 or stop < start:
        raise ValueError(f"--set {spec!r}: a range needs START <= STOP and STEP > 0")
    count = int((stop - start) / step) + 1
    whole = all(d == d.to_integral_value() and "." not in p and "e" not in p.lower() for d, p in zip((start, stop, step), parts))
    return [int(start + i * step) if whole else float(start + i * step) for i in range(count)]


def grid(parameters: Sequence[Parameter]) -> list[dict]:
    """The cells: every combination of the parameters' values, the first parameter's slowest.

    >>> grid([parse_set("a.b=1,2"), parse_set("c.d=x,y")])
    [{'a.b': 1, 'c.d': 'x'}, {'a.b': 1, 'c.d': 'y'}, {'a.b': 2, 'c.d': 'x'}, {'a.b': 2, 'c.d': 'y'}]
    """
    names = [p.name for p in parameters]
    if len(set(names)) != len(names) or len({k for p in parameters for k in p.keys}) != sum(len(p.keys) for p in parameters):
        raise ValueError("two --set options name the same key")
    return [dict(zip(names, combo)) for combo in itertools.product(*(p.values for p in parameters))]


def _set_key(doc: dict, key: str, value, spec: str) -> None:
    """Sets the dotted ``key`` of the scenario document ``doc``. Its tables must exist (every
    table of the scenario is in its full TOML); a key missing from its table may be an optional
    one (``planner.max_depth``), left to the core to accept or to name as unknown."""
    *path, last = key.split(".")
    node = doc
    for depth, part in enumerate([*path, last]):
        where = ".".join([*path, last][:depth]) or "the scenario"
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ValueError(f"--set {spec}: {key}: {where} is a list of {len(node)}; use an index from 0 to {len(node) - 1}")
            part = int(part)
        elif not isinstance(node, dict) or (part not in node and depth < len(path)):
            known = ", ".join(node) if isinstance(node, dict) else "no keys"
            raise ValueError(f"--set {spec}: {key}: no such scenario key ({where} has {known})")
        if depth == len(path):
            node[part] = value
        else:
            node = node[part]


def cell_scenario(base_toml: str, cell: dict, parameters: Sequence[Parameter], targets: Sequence[Target], solvers: Sequence[str] = (), budget: dict | None = None) -> Scenario:
    """The scenario of one cell, validated with its targets and the planners of ``solvers``
    (:func:`ubnav.missions.check_planning`, with the ``budget``: ``planning_time``,
    ``simulations``); an error names the --set options and the key.

    >>> from ubnav.scenarios import load_scenario, scenario_value
    >>> move = parse_set("rewards.move=-5")
    >>> scenario_value(cell_scenario(load_scenario("paper-five-obstacles").to_toml(), {"rewards.move": -5}, [move], []), "rewards.move")
    -5.0
    """
    doc = tomllib.loads(base_toml)
    for p in parameters:
        for key in p.keys:
            _set_key(doc, key, cell[p.name], p.spec)
    source = " ".join(f"--set {p.name}={_show(cell[p.name])}" for p in parameters)
    try:
        scenario = Scenario.from_toml(tomli_w.dumps(doc), source)
    except ScenarioError as e:
        raise ValueError(str(e)) from None  # the core's message names the source: the --set options
    try:
        check_planning(scenario, targets, solvers, **(budget or {}))
    except ValueError as e:
        raise ValueError(f"{source}: {e}") from None
    return scenario


def _show(value) -> str:
    return json.dumps(value) if not isinstance(value, str) else value


def _cell_scenarios(base_toml: str, parameters: Sequence[Parameter], cells: Sequence[dict], targets: Sequence[Target], solvers: Sequence[str], budget: dict) -> list[Scenario]:
    """Every cell's scenario, validated (values can depend on each other: ``rewards.discount=1``
    needs ``planner.max_depth``), with the targets and planners checked once per value, in the
    first cell that holds it: building each target's model is the costly part, and it then
    grows with the values, not the cells. An error names the cell's --set options."""
    checked: set[tuple[str, str]] = set()
    scenarios = []
    for cell in cells:
        fresh = {(p.name, _show(cell[p.name])) for p in parameters} - checked
        scenarios.append(cell_scenario(base_toml, cell, parameters, targets if fresh else [], solvers if fresh else [], budget))
        checked |= fresh
    return scenarios


def sweep(
    scenario: Scenario | str,
    sets: Sequence[str | Parameter],
    *,
    out_dir: Path | str,
    solvers: Sequence[str] = ("pomcp",),
    targets: Sequence[Target] | None = None,
    runs: int = 100,
    seed: int = 0,
    planning_time: float | None = None,
    simulations: int | None = None,
    jobs: int = 1,
    ray: str | None = None,
    on_run: Callable[[dict], None] | None = None,
    on_start: Callable[[int], None] | None = None,
):
    """Evaluates every cell of the grid of ``sets`` (``"KEY=V1,V2"`` texts or
    :class:`Parameter`) and returns the results as a pandas DataFrame (also ``DIR/sweep.csv``
    and ``DIR/sweep.parquet``). Every cell is validated before anything flies; a sweep resumes
    in ``out_dir`` like :func:`ubnav.missions.evaluate` (``runs`` and ``solvers`` may change,
    nothing else). ``on_start(total)`` is told the number of missions, ``on_run(summary)`` of
    each run kept.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     table = sweep("paper-five-obstacles", ["rewards.move=-2,-5"], targets=[(5.0, 1.0, 0.15)], runs=1, simulations=100, out_dir=d)
    >>> list(table["rewards.move"]), list(table["runs"])
    ([-2, -5], [1, 1])
    """
    base = load_scenario(scenario) if not isinstance(scenario, Scenario) else scenario
    parameters = [s if isinstance(s, Parameter) else parse_set(s) for s in sets]
    if not parameters:
        raise ValueError("a sweep needs at least one --set")
    cells = grid(parameters)
    targets = [tuple(t) for t in (targets if targets is not None else base.target_locations)]
    runner = make_runner(jobs, ray)
    base_toml = base.to_toml()
    budget = {"planning_time": planning_time, "simulations": simulations}
    scenarios = _cell_scenarios(base_toml, parameters, cells, targets, solvers, budget)
    out_dir = Path(out_dir)
    cells_dir = make_dir(out_dir / "cells", "sweep directory")
    settings = {
        "scenario": base_toml,
        "parameters": {p.name: list(p.values) for p in parameters},
        "targets": [list(t) for t in targets],
        "seed": seed,
        "planning_time": planning_time,
        "simulations": simulations,
    }
    check_settings(out_dir / SWEEP_FILE, any(cells_dir.glob("*/runs/*.json")), settings, "sweep")
    plans = [plan_evaluation(s, solvers=solvers, targets=targets, runs=runs, out_dir=cells_dir / _cell_dir(i), seed=seed, planning_time=planning_time, simulations=simulations) for i, s in enumerate(scenarios)]
    if on_start:
        on_start(sum(len(p.todo) + len(p.finished) for p in plans))
    try:
        summaries = fly_evaluations(plans, runner, on_run)
    except KeyboardInterrupt:
        _write_results(out_dir, parameters, cells, [read_json(p.out_dir / "summary.json", "evaluation summary") for p in plans])
        raise
    return _write_results(out_dir, parameters, cells, summaries)


def _cell_dir(index: int) -> str:
    return f"cell-{index:03d}"


def _write_results(out_dir: Path, parameters: Sequence[Parameter], cells: Sequence[dict], summaries: Sequence[list[dict]]):
    import pandas as pd

    columns = ["cell", *(p.name for p in parameters), *SUMMARY_FIELDS]
    rows = [{"cell": _cell_dir(i)} | cell | row | {"target": " ".join(f"{v:g}" for v in row["target"])} for i, (cell, rows_) in enumerate(zip(cells, summaries)) for row in rows_]
    table = pd.DataFrame(rows, columns=columns)
    table.to_parquet(out_dir / "sweep.parquet", index=False)
    write_text(out_dir / "sweep.csv", table.to_csv(index=False), "sweep results")
    return table


def read_sweep(out_dir: Path | str):
    """A sweep's results (``DIR/sweep.parquet``) and its parameters' names, in order.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = sweep("paper-five-obstacles", ["rewards.move=-2,-5"], targets=[(5.0, 1.0, 0.15)], runs=1, simulations=100, out_dir=d)
    ...     table, parameters = read_sweep(d)
    >>> parameters, len(table)
    (['rewards.move'], 2)
    """
    import pandas as pd

    out_dir = Path(out_dir)
    settings = read_json(out_dir / SWEEP_FILE, "sweep settings")
    path = out_dir / "sweep.parquet"
    if not path.exists():
        raise ValueError(f"{out_dir}: no sweep.parquet (run `ubnav sweep ... --out {out_dir}` first)")
    return pd.read_parquet(path), list(settings["parameters"])
