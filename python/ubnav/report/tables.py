"""Result tables: a mission's summary, and the results beside the paper's Table 3."""

from __future__ import annotations

import csv
import html
import io
import math
from collections.abc import Sequence

# Vanegas & Gonzalez (2016), Table 3: flight time to the target in simulation and in real
# flight (s), and the real-flight success rate (no collision, %).
PAPER_TABLE3 = (
    {"solver": "pomcp", "obstacles": 5, "target": (5.0, 6.0, 0.15), "time_sim": 14.0, "time_real": 25.0, "success_real": 100.0},
    {"solver": "pomcp", "obstacles": 4, "target": (2.65, -2.33, 0.15), "time_sim": 20.0, "time_real": 21.0, "success_real": 100.0},
    {"solver": "abt", "obstacles": 5, "target": (5.0, 6.0, 0.15), "time_sim": 16.0, "time_real": 25.0, "success_real": 90.0},
    {"solver": "abt", "obstacles": 4, "target": (2.65, -2.33, 0.15), "time_sim": 19.0, "time_real": 27.0, "success_real": 80.0},
)

# The scenarios Table 3 was flown in (its rows are compared only in these).
PAPER_SCENARIOS = ("paper-five-obstacles", "paper-four-obstacles-tags")

COMPARISON_HEADERS = (
    "solver",
    "obstacles",
    "target (m)",
    "runs",
    "success",
    "collision",
    "flight time (s, mean ± SD)",
    "paper: flight time, simulation (s)",
    "paper: flight time, real (s)",
    "paper: success, real",
)


def _same_target(a, b) -> bool:
    return all(abs(float(x) - float(y)) < 1e-6 for x, y in zip(a, b))


def paper_row(solver: str, target, obstacles: int) -> dict | None:
    """Table 3's row for this solver, target and number of obstacles, if it has one."""
    for row in PAPER_TABLE3:
        if row["solver"] == solver.lower() and row["obstacles"] == obstacles and _same_target(row["target"], target):
            return row
    return None


def _pt(p) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _pct(v) -> str:
    return "—" if v is None else f"{100 * v:.0f}%"


def _time(mean, sd, n_success: int | None = None) -> str:
    if mean is None:
        return "— (no success)"
    return f"{mean:.1f}" if sd is None or (n_success is not None and n_success < 2) else f"{mean:.1f} ± {sd:.1f}"


def comparison(results: Sequence[dict], obstacles: int, scenario: str | None = None) -> list[list[str]]:
    """Rows of :data:`COMPARISON_HEADERS`: every result row (``summary.json`` rows, or one built
    from a mission), and when ``scenario`` is one of the paper's (:data:`PAPER_SCENARIOS`, or
    not given) Table 3's numbers beside it, then Table 3's rows that were not run.

    >>> row = {"solver": "pomcp", "target": [5, 1, 0.15], "runs": 1, "success_rate": 1.0, "collision_rate": 0.0, "flight_time_mean": 9.0, "flight_time_sd": None}
    >>> len(comparison([row], 5, "my-room")), len(comparison([row], 5, "paper-five-obstacles"))
    (1, 5)
    """
    paper = scenario is None or scenario in PAPER_SCENARIOS
    rows, used = [], set()
    for r in results:
        ref = paper_row(r["solver"], r["target"], obstacles) if paper else None
        if ref:
            used.add(PAPER_TABLE3.index(ref))
        n_success = round(r["success_rate"] * r["runs"])
        rows.append(
            [
                r["solver"].upper() if r["solver"] in ("pomcp", "abt") else r["solver"],
                str(obstacles),
                _pt(r["target"]),
                str(r["runs"]),
                _pct(r["success_rate"]),
                _pct(r.get("collision_rate")),
                _time(r.get("flight_time_mean"), r.get("flight_time_sd"), n_success),
                f"{ref['time_sim']:g}" if ref else "—",
                f"{ref['time_real']:g}" if ref else "—",
                f"{ref['success_real']:g}%" if ref else "—",
            ]
        )
    for i, ref in enumerate(PAPER_TABLE3):
        if paper and i not in used:
            rows.append([ref["solver"].upper(), str(ref["obstacles"]), _pt(ref["target"]), "not run here", "", "", "", f"{ref['time_sim']:g}", f"{ref['time_real']:g}", f"{ref['success_real']:g}%"])
    return rows


def mission_result(record: dict) -> dict:
    """A mission as a one-run result row (the shape of ``summary.json`` rows)."""
    ok = record["outcome"] == "detected"
    return {
        "solver": record["solver"],
        # A real flight has no true target: the prior's mean stands for it.
        "target": record["target"] or record["target_belief_mean"],
        "runs": 1,
        "success_rate": 1.0 if ok else 0.0,
        "collision_rate": 1.0 if record["outcome"] == "collision" else 0.0,
        "flight_time_mean": record["flight_time"] if ok else None,
        "flight_time_sd": None,
    }


def end_reason(record: dict) -> str | None:
    """Why the mission ended, where an event says (a failsafe, a failed take-off, a pilot): the
    detail of the last event of the outcome's kind."""
    details = [e["detail"] for e in record.get("events", []) if e["kind"] == record["outcome"]]
    return details[-1] if details else None


def mission_summary(record: dict, final_error: float | None) -> list[list[str]]:
    """A mission's key figures as (item, value) rows."""
    timing = record.get("timing") or {}
    plans = timing.get("planning_seconds") or []
    sims = [r["planner"]["simulations"] for r in record["records"] if r.get("planner")]
    rows = [
        ["scenario", record["scenario"]],
        ["solver, seed, clock", f"{record['solver']}, {record.get('seed', '?')}, {record.get('clock', '?')}"],
        ["start (m)", _pt(record["start"])],
        ["target (m)", _pt(record["target"]) if record["target"] else "unknown (a real vehicle)"],
        ["outcome", record["outcome"]],
        *([["reason", reason]] if (reason := end_reason(record)) else []),
        ["flight time (s)", f"{record['flight_time']:.1f}"],
        ["actions", f"{record['steps']}: " + ", ".join(r["action_name"] for r in record["records"]) if record["records"] else "none"],
        ["discounted return", f"{record['discounted_return']:.1f}"],
        ["AR-tag fixes (100 Hz samples)", str(record.get("tag_fixes", 0))],
        ["events", ", ".join(f"{e['kind']} at {e['time']:.1f} s" for e in record.get("events", [])) or "none"],
    ]
    if record.get("detected_target_position"):
        rows.append(["target seen at (m)", _pt(round(v, 2) for v in record["detected_target_position"])])
    if final_error is not None and not math.isnan(final_error):
        rows.append(["final estimate error, x–y (m)", f"{final_error:.2f}"])
    if sims:
        rows.append(["simulations per step (mean)", f"{sum(sims) / len(sims):.0f}"])
    if plans:
        rows.append(["planning time per step (mean, s)", f"{sum(plans) / len(plans):.3f}"])
    return rows


def to_markdown(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
    lines = ["| " + " | ".join(esc(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def to_html(headers: Sequence[str] | None, rows: Sequence[Sequence[str]], cls: str = "results") -> str:
    out = [f'<table class="{cls}">']
    if headers:
        out.append("<thead><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in headers) + "</tr></thead>")
    out.append("<tbody>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def to_csv(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(headers)
    w.writerows(rows)
    return buf.getvalue()
