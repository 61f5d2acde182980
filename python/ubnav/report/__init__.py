"""Reports of missions and evaluations: static figures, an animation, result tables beside the
paper's Table 3, and one self-contained interactive HTML page.

``make_report(path)`` takes a mission (``mission.json`` or the directory holding it) or an
evaluation directory (``summary.json`` and ``runs/``) and writes everything into
``path/report/`` (or ``out_dir``). The scenario drawn is the one flown, which the records keep;
a ``scenario`` given (a :class:`ubnav.Scenario`, a file or a name) that differs from it gets a
warning. Records made before the scenario was kept need ``scenario`` unless they name a
built-in one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ubnav.files import make_dir
from ubnav.report.data import Evaluation, Mission, ReportError, Scene, load

__all__ = ["Report", "ReportError", "make_report"]

ANIMATIONS = ("gif", "mp4", "none")


@dataclass
class Report:
    kind: str  # "mission" or "evaluation"
    out_dir: Path
    html: Path | None
    files: list[Path] = field(default_factory=list)
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        main = self.html or (self.files[0] if self.files else self.out_dir)
        return f"report: {main} ({len(self.files)} files in {self.out_dir}, {self.seconds:.1f} s)"


def _out_dir(source: Path, out_dir) -> Path:
    if out_dir is not None:
        return Path(out_dir)
    return (source.parent if source.is_file() else source) / "report"


def make_report(source, *, scenario=None, out_dir=None, animation: str = "gif", html: bool = True, max_frames: int = 60) -> Report:
    """Writes the report of ``source`` and returns what was written. Raises :class:`ReportError`
    (a ``ValueError``) naming the problem when the input is missing, broken or not a mission or
    evaluation."""
    started = time.perf_counter()
    if animation not in ANIMATIONS:
        raise ReportError(f"animation {animation!r}: use one of {', '.join(ANIMATIONS)}")
    if max_frames < 2:
        raise ReportError("max_frames must be at least 2")
    source = Path(source)
    warnings: list[str] = []
    data = load(source, scenario, warnings)
    out = _out_dir(source, out_dir)
    make_dir(out, "report directory", ReportError)
    if isinstance(data, Mission):
        report = _mission_report(data, out, animation, html, max_frames)
    else:
        report = _evaluation_report(data, out, animation, html, max_frames)
    report.seconds = time.perf_counter() - started
    report.warnings = warnings
    return report


def _final_error(m: Mission) -> float | None:
    if not m.record["trajectory"]["true_pose"]:
        return None
    return float(np.hypot(*(m.est[-1, :2] - m.true[-1, :2])))


def _mission_figures(m: Mission, out: Path, animation: str, max_frames: int, prefix: str = "") -> list[tuple[str, Path]]:
    from ubnav.report import figures
    from ubnav.report.animation import mission_animation

    if not m.records:
        return []  # no belief, estimate or flight to show: the mission ended before its first action
    scene = m.scene
    about = f"{m.record['scenario']}, {m.label}, seed {m.record['seed']}"
    figs = [
        (f"Belief evolution (paper Figure 5): UAV particles (blue) and target particles (red) at the start, midway, when an AR tag was read and at the last action — {about}.", figures.belief_evolution(scene, m, out / f"{prefix}belief.png")),
        (f"On-board estimate versus the true path (paper Figure 8), AR-tag fixes marked, and the position error over time — {about}.", figures.estimate_vs_truth(scene, m, out / f"{prefix}estimate.png")),
    ]
    if animation != "none":
        figs.append((f"Animation of the mission: vehicle, on-board estimate, particles, camera footprint and the action flown — {about}.", mission_animation(scene, m, out / f"{prefix}animation", fmt=animation, max_frames=max_frames)))
    return figs


def _mission_report(m: Mission, out: Path, animation: str, html: bool, max_frames: int) -> Report:
    from ubnav.report import figures, tables

    scene = m.scene
    ended = f"after {m.record['flight_time']:.1f} s" if m.records else "before its first action"
    title = f"{m.record['scenario']}: {m.label}, seed {m.record['seed']} — {m.outcome} {ended}"
    figs = [(f"Trajectory in 3D and from above (paper Figures 6, 7, 9, 10) — {m.label}.", figures.trajectories(scene, [(m.target, [m])], out / "trajectory.png", title))]
    figs += _mission_figures(m, out, animation, max_frames)
    summary = tables.mission_summary(m.record, _final_error(m))
    comparison = tables.comparison([tables.mission_result(m.record)], len(scene.obstacles), scene.name)
    written = _write_tables(out, title, [("Mission", ["item", "value"], summary)], comparison, [p for _, p in figs])
    page = None
    if html:
        from ubnav.report import html as html_page

        scenes = [(m.label, html_page.interactive_figure(scene, m))]
        tabs = [("Mission", tables.to_html(None, summary, "summary")), ("Results beside the paper's Table 3", tables.to_html(tables.COMPARISON_HEADERS, comparison))]
        page = out / "report.html"
        page.write_text(html_page.page(title, f"mission record: {m.path}", scenes, tabs, figs, [p.name for _, p in figs] + [p.name for p in written]))
    files = [p for _, p in figs] + written + ([page] if page else [])
    return Report("mission", out, page, files)


def _evaluation_report(ev: Evaluation, out: Path, animation: str, html: bool, max_frames: int) -> Report:
    from ubnav.report import figures, tables

    scene = ev.scene
    n_runs = max(r["runs"] for r in ev.rows)
    title = f"{scene.name}: evaluation of {', '.join(ev.solvers)} — {len(ev.targets)} target(s), {n_runs} runs each"
    figs = []
    groups = [(t, [ev.missions[(s, ti)] for s in ev.solvers if (s, ti) in ev.missions]) for ti, t in enumerate(ev.targets)]
    groups = [(t, ms) for t, ms in groups if ms]
    if groups:
        figs.append(("Trajectories of run 0 per target, solvers in their colours (POMCP red, ABT black, as in the paper's Figures 6, 7, 9, 10).", figures.trajectories(scene, groups, out / "trajectories.png", f"{scene.name}: trajectories of run 0")))
    figs.append(("Outcomes per solver and target: success (target detected, no collision), collision, leaving the region, timeout, and any failsafe or error ending.", figures.outcome_rates(ev, out / "outcomes.png")))
    figs.append(("Flight time to detection over the successful runs, per target and solver, with Table 3's times where the paper has the row.", figures.flight_times(ev, out / "flight_times.png")))
    first = ev.first_mission
    if first is not None:
        figs += _mission_figures(first, out, animation, max_frames)
    comparison = tables.comparison(ev.rows, len(scene.obstacles), scene.name)
    per_run = [[r["solver"], tables._pt(ev.targets[r["target"]]), str(r["run"]), r["outcome"], f"{r['flight_time']:.1f}"] for r in ev.runs]
    written = _write_tables(out, title, [], comparison, [p for _, p in figs])
    page = None
    if html:
        from ubnav.report import html as html_page

        scenes = [(f"run 0: {m.label}", html_page.interactive_figure(scene, m)) for (_, _), m in sorted(ev.missions.items(), key=lambda kv: (ev.solvers.index(kv[0][0]) if kv[0][0] in ev.solvers else 99, kv[0][1]))]
        tabs = [
            ("Results beside the paper's Table 3", tables.to_html(tables.COMPARISON_HEADERS, comparison)),
            ("Runs", f"<details><summary>{len(per_run)} runs</summary>" + tables.to_html(["solver", "target (m)", "run", "outcome", "flight time (s)"], per_run, "runs") + "</details>"),
        ]
        page = out / "report.html"
        page.write_text(html_page.page(title, f"evaluation directory: {ev.path}", scenes, tabs, figs, [p.name for _, p in figs] + [p.name for p in written]))
    files = [p for _, p in figs] + written + ([page] if page else [])
    return Report("evaluation", out, page, files)


def _write_tables(out: Path, title: str, summaries, comparison, figure_paths) -> list[Path]:
    from ubnav.report import tables

    md = [f"# {title}", ""]
    for heading, headers, rows in summaries:
        md += [f"## {heading}", "", tables.to_markdown(headers, rows)]
    md += ["## Results beside the paper's Table 3", "", tables.to_markdown(tables.COMPARISON_HEADERS, comparison)]
    md += ["## Figures", ""] + [f"- `{p.name}`" for p in figure_paths] + [""]
    summary_md = out / "summary.md"
    summary_md.write_text("\n".join(md))
    csv_path = out / "table3.csv"
    csv_path.write_text(tables.to_csv(tables.COMPARISON_HEADERS, comparison))
    return [summary_md, csv_path]
