"""The report of a sweep (`ubnav sweep`): each outcome against each parameter with 95% intervals,
a heat map of the success rate over two parameters, the results pooled over the targets, and
the recommended setting.

The criterion: the highest success rate over all targets (each solver on its own); between
cells with the same rate, the shorter mean flight time of the successful missions. The
discounted return is shown but not compared: it is measured in the rewards a sweep may change.
Cells whose 95% interval of the success rate holds the best cell's rate are listed as
indistinguishable from it at the sweep's number of runs.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ubnav.campaigns import read_sweep
from ubnav.files import make_dir, write_text
from ubnav.outcomes import SUMMARISED
from ubnav.report import style
from ubnav.report.figures import _figure, save

Z95 = 1.959963984540054
RATES = tuple((k.rate, k.label) for k in SUMMARISED if k.always_drawn)
MEANS = (("flight_time", "flight time of successes (s)"), ("return", "discounted return"))


def wilson(successes: float, n: int) -> tuple[float, float]:
    """The 95% Wilson score interval of a rate.

    >>> [round(v, 3) for v in wilson(20, 40)]
    [0.352, 0.648]
    """
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def _pooled_mean(groups: list[tuple[int, float, float]]) -> tuple[float, float, int]:
    """Mean, SD and count of the union of groups given as (count, mean, SD)."""
    groups = [(n, m, s) for n, m, s in groups if n > 0 and m == m]
    total = sum(n for n, _, _ in groups)
    if total == 0:
        return (math.nan, math.nan, 0)
    mean = sum(n * m for n, m, _ in groups) / total
    squares = sum((n - 1) * (s if s == s else 0.0) ** 2 + n * (m - mean) ** 2 for n, m, s in groups)
    return (mean, math.sqrt(squares / (total - 1)) if total > 1 else 0.0, total)


def pool(rows) -> dict:
    """Rows of one solver (any targets and cells) as one result: rates with their 95% intervals,
    the flight time and return with 95% intervals of their means."""
    n = int(rows["runs"].sum())
    out = {"runs": n}
    for column, _ in RATES:
        k = float((rows[column] * rows["runs"]).sum())
        out[column] = k / n
        out[column + "_low"], out[column + "_high"] = wilson(k, n)
    successes = (rows["success_rate"] * rows["runs"]).round().astype(int)
    flight = _pooled_mean(list(zip(successes, rows["flight_time_mean"], rows["flight_time_sd"])))
    returns = _pooled_mean(list(zip(rows["runs"], rows["return_mean"], rows["return_stderr"] * np.sqrt(rows["runs"]))))
    for name, (mean, sd, count) in (("flight_time", flight), ("return", returns)):
        half = Z95 * sd / math.sqrt(count) if count else math.nan
        out[name + "_mean"], out[name + "_low"], out[name + "_high"] = mean, mean - half, mean + half
    return out


def pooled_table(table, parameters: list[str]):
    """One row per cell and solver, pooled over the targets."""
    import pandas as pd

    rows = [{"cell": cell, **dict(zip(parameters, values)), "solver": solver} | pool(group) for (cell, *values, solver), group in table.groupby(["cell", *parameters, "solver"], sort=False)]
    return pd.DataFrame(rows)


@dataclass
class Recommendation:
    solver: str
    best: dict
    indistinguishable: list[dict] = field(default_factory=list)


def recommend(pooled, parameters: list[str]) -> list[Recommendation]:
    """The best cell of each solver by the criterion of this module."""
    out = []
    for solver, rows in pooled.groupby("solver", sort=False):
        ranked = rows.assign(_time=rows["flight_time_mean"].fillna(math.inf)).sort_values(["success_rate", "_time"], ascending=[False, True])
        best = ranked.iloc[0]
        # The bound of a rate of 1 may fall short of 1 by rounding.
        same = ranked[(ranked["success_rate_high"] >= best["success_rate"] - 1e-9) & (ranked["cell"] != best["cell"])]
        out.append(Recommendation(solver, best.to_dict(), [r.to_dict() for _, r in same.iterrows()]))
    return out


def _setting(row: dict, parameters: list[str]) -> str:
    return ", ".join(f"{p} = {_value(row[p])}" for p in parameters)


def _value(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in values)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-")


def parameter_figure(pooled, parameters: list[str], parameter: str, path: Path) -> Path:
    """Each outcome against ``parameter`` with 95% intervals, one line per solver (pooled over
    the targets and, when there are any, the other parameters' values)."""
    fig = _figure(12, 6.5)
    axes = fig.subplots(2, 3)
    panels = [(c, label, True) for c, label in RATES] + [(c, label, False) for c, label in MEANS]
    solvers = list(dict.fromkeys(pooled["solver"]))
    values = list(dict.fromkeys(pooled[parameter]))
    numeric = _numeric(values)
    xs = values if numeric else list(range(len(values)))
    others = [p for p in parameters if p != parameter]
    for solver in solvers:
        rows = pooled[pooled["solver"] == solver]
        colour = style.solver_colour(solver, solvers)
        merged = [_merge(rows[rows[parameter] == v]) for v in values] if others else [rows[rows[parameter] == v].iloc[0].to_dict() for v in values]
        for ax, (column, label, is_rate) in zip(axes.flat, panels):
            key = column if is_rate else column + "_mean"
            y = np.array([m[key] for m in merged], dtype=float)
            low = np.array([m[column + "_low"] for m in merged], dtype=float)
            high = np.array([m[column + "_high"] for m in merged], dtype=float)
            # Clipped at 0: a rate of 1 and its interval's bound differ by rounding.
            ax.errorbar(xs, y, yerr=np.maximum(0, [y - low, high - y]), color=colour, marker="o", capsize=3, label=solver)
            ax.set_title(label)
            if is_rate:
                ax.set_ylim(-0.03, 1.03)
    for ax in axes.flat:
        ax.set_xlabel(parameter)
        if not numeric or len(values) <= 12:
            ax.set_xticks(xs, [_value(v) for v in values])
        ax.grid(alpha=0.3)
    axes.flat[0].legend(loc="lower left")
    scope = "all targets" + (f", averaged over {', '.join(others)}" if others else "")
    fig.suptitle(f"Outcomes against {parameter} (95% intervals; {scope})")
    fig.tight_layout()
    return save(fig, path)


def _merge(rows) -> dict:
    """Cells of one parameter value (the others' values differing) pooled, by run counts."""
    n = rows["runs"].sum()
    out = {}
    for column, _ in RATES:
        k = float((rows[column] * rows["runs"]).sum())
        out[column] = k / n
        out[column + "_low"], out[column + "_high"] = wilson(k, int(n))
    for name, _ in MEANS:
        weights = rows["runs"] / n
        out[name + "_mean"] = float((rows[name + "_mean"] * weights).sum())
        out[name + "_low"] = float((rows[name + "_low"] * weights).sum())
        out[name + "_high"] = float((rows[name + "_high"] * weights).sum())
    return out


def heat_map(pooled, first: str, second: str, solver: str, path: Path) -> Path:
    """The success rate over all targets for each pair of values of two parameters."""
    rows = pooled[pooled["solver"] == solver]
    xs = list(dict.fromkeys(rows[first]))
    ys = list(dict.fromkeys(rows[second]))
    grid = np.full((len(ys), len(xs)), np.nan)
    for _, r in rows.iterrows():
        grid[ys.index(r[second]), xs.index(r[first])] = r["success_rate"]
    fig = _figure(1.2 + 0.9 * len(xs), 1.2 + 0.6 * len(ys))
    ax = fig.add_subplot()
    image = ax.imshow(grid, vmin=0, vmax=1, cmap="viridis", origin="lower", aspect="auto")
    for (j, i), v in np.ndenumerate(grid):
        if v == v:
            ax.text(i, j, f"{v:.0%}", ha="center", va="center", color="white" if v < 0.6 else "black", fontsize=8)
    ax.set_xticks(range(len(xs)), [_value(v) for v in xs])
    ax.set_yticks(range(len(ys)), [_value(v) for v in ys])
    ax.set_xlabel(first)
    ax.set_ylabel(second)
    ax.set_title(f"{solver}: success rate over all targets")
    fig.colorbar(image, ax=ax, label="success rate")
    fig.tight_layout()
    return save(fig, path)


@dataclass
class SweepReport:
    page: Path
    figures: list[Path]
    recommendation: str


def _rate(row: dict, column: str) -> str:
    return f"{row[column]:.0%} [{row[column + '_low']:.0%}, {row[column + '_high']:.0%}]"


def _mean(row: dict, name: str) -> str:
    return "—" if row[name + "_mean"] != row[name + "_mean"] else f"{row[name + '_mean']:.1f} [{row[name + '_low']:.1f}, {row[name + '_high']:.1f}]"


def _markdown_table(pooled, parameters: list[str]) -> list[str]:
    head = [*parameters, "solver", "runs", "success [95%]", "collision", "left region", "timeout", "flight time (s) [95%]", "return [95%]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in pooled.iterrows():
        cells = [*(_value(r[p]) for p in parameters), r["solver"], str(r["runs"]), _rate(r, "success_rate"), f"{r['collision_rate']:.0%}", f"{r['out_of_region_rate']:.0%}", f"{r['timeout_rate']:.0%}", _mean(r, "flight_time"), _mean(r, "return")]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def recommendation_text(recommendations: list[Recommendation], parameters: list[str]) -> str:
    lines = []
    for rec in recommendations:
        b = rec.best
        lines.append(f"recommended for {rec.solver}: {_setting(b, parameters)} (success {_rate(b, 'success_rate')} over {b['runs']} missions, flight time {_mean(b, 'flight_time')} s)")
        if rec.indistinguishable:
            close = "; ".join(f"{_setting(r, parameters)} ({r['success_rate']:.0%})" for r in rec.indistinguishable)
            lines.append(f"  within its 95% interval: {close}")
    return "\n".join(lines)


def _varied(table, parameters: list[str]) -> tuple[list[str], dict]:
    """The parameters that take more than one value (all of them when none does), and the
    values of the others, which are settings of the whole sweep (``--set planner.max_depth=460``
    beside a discount sweep), not dimensions to plot."""
    counts = {p: table[p].nunique() for p in parameters}
    varied = [p for p in parameters if counts[p] > 1] or list(parameters)
    return varied, {p: table[p].iloc[0] for p in parameters if p not in varied}


def sweep_report(sweep_dir: Path | str, out_dir: Path | str | None = None) -> SweepReport:
    """Writes the report of the sweep in ``sweep_dir`` into ``out_dir`` (default
    ``sweep_dir/report``): ``sweep.md``, ``results.csv`` (pooled over the targets) and the figures."""
    sweep_dir = Path(sweep_dir)
    table, all_parameters = read_sweep(sweep_dir)
    out = make_dir(Path(out_dir) if out_dir is not None else sweep_dir / "report", "report directory")
    parameters, fixed = _varied(table, all_parameters)
    pooled = pooled_table(table, parameters)
    write_text(out / "results.csv", pooled.to_csv(index=False), "pooled sweep results")
    figures = [parameter_figure(pooled, parameters, p, out / f"outcomes-vs-{_slug(p)}.png") for p in parameters]
    if len(parameters) >= 2:
        figures += [heat_map(pooled, parameters[0], parameters[1], s, out / f"success-{_slug(parameters[0])}-{_slug(parameters[1])}-{_slug(s)}.png") for s in dict.fromkeys(pooled["solver"])]
    text = recommendation_text(recommend(pooled, parameters), parameters)
    page = [
        f"# Sweep {sweep_dir}",
        "",
        "Results over all targets, with 95% intervals (Wilson for rates, normal for means).",
        "",
        *([f"The same in every cell: {_setting(fixed, list(fixed))}.", ""] if fixed else []),
        *_markdown_table(pooled, parameters),
        "",
        "## Recommended setting",
        "",
        "Criterion: the highest success rate over all targets; between equal rates, the shorter mean flight time of the successful missions (the return is not compared: a sweep may change the rewards it is measured in).",
        "",
        *(f"- {line.strip()}" for line in text.splitlines()),
        "",
        *(f"![{f.stem}]({f.name})" for f in figures),
        "",
    ]
    path = write_text(out / "sweep.md", "\n".join(page), "sweep report")
    return SweepReport(path, figures, text)
