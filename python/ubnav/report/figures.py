"""Static figures (PNG) with matplotlib's object API on the Agg canvas (headless).

- :func:`trajectories` — paths in 3D and from above (paper Figures 6, 7, 9, 10);
- :func:`belief_evolution` — UAV and target particles at chosen steps (Figure 5);
- :func:`estimate_vs_truth` — on-board estimate against the true path, tag fixes marked (Figure 8);
- :func:`outcome_rates`, :func:`flight_times` — an evaluation's results per solver and target;
- :func:`scenario_figure` — a scenario before it is flown (``ubnav scenario draw``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch

from ubnav import outcomes
from ubnav.outcomes import SUMMARISED
from ubnav.report import style
from ubnav.report.data import Evaluation, Mission, Scene
from ubnav.report.tables import paper_row

DPI = 110
LETTERS = "abcdefghijklmnopqrstuvwxyz"


def _figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    fig.savefig(path, dpi=dpi, facecolor="white")
    return path


def _end_marks_top(ax, scene: Scene, m: Mission, colour: str) -> None:
    end = m.end_pose
    if m.outcome == "detected":
        ax.add_patch(style.footprint_patch(scene.footprint(end, m.target), zorder=6))
    elif m.outcome in ("collision", "out_of_region"):
        ax.plot(end[0], end[1], marker="X", ms=10, color=colour, mec="white", zorder=7)


ALTITUDE_CMAP = "viridis"


def _path_top(ax, scene: Scene, m: Mission, colour: str) -> LineCollection:
    """The path from above, coloured by altitude (a low box overflown is not a crossing), with
    a thin line in the solver's colour along it."""
    xy = m.true[:, :2]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    altitude = LineCollection(segments, cmap=ALTITUDE_CMAP, norm=Normalize(scene.region_min[2], scene.region_max[2]), lw=3.6, zorder=5, capstyle="round")
    altitude.set_array(0.5 * (m.true[:-1, 2] + m.true[1:, 2]))
    ax.add_collection(altitude)
    ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.9, zorder=5.5)
    return altitude


def _path_3d(ax, scene: Scene, m: Mission, colour: str) -> None:
    # The path's shadow on the floor and a drop line every second, to read the altitude off.
    floor = np.full(len(m.true), scene.region_min[2])
    ax.plot(m.true[:, 0], m.true[:, 1], floor, color=colour, lw=0.8, alpha=0.3, zorder=3)
    for i in m.flight[:: 10]:
        ax.plot([m.true[i, 0]] * 2, [m.true[i, 1]] * 2, [scene.region_min[2], m.true[i, 2]], color=colour, lw=0.5, alpha=0.3, zorder=3)
    ax.plot(m.true[:, 0], m.true[:, 1], m.true[:, 2], color=colour, lw=1.8, zorder=10)
    end = m.end_pose
    if m.outcome == "detected":
        fp = scene.footprint(end, m.target)
        ring = np.vstack([fp, fp[:1]])
        ax.plot(ring[:, 0], ring[:, 1], np.zeros(len(ring)), color=style.FOOTPRINT, lw=1.4, zorder=4)
    elif m.outcome in ("collision", "out_of_region"):
        ax.scatter([end[0]], [end[1]], [end[2]], marker="X", s=70, color=colour, zorder=7)


def _markers_top(ax, scene: Scene, targets) -> None:
    ax.plot(*scene.start[:2], marker="^", color=style.START, ms=9, mec="black", ls="none", zorder=8)
    for t in targets:
        ax.plot(t[0], t[1], marker="*", color=style.TARGET, ms=14, mec="black", ls="none", zorder=8)


def _markers_3d(ax, scene: Scene, targets) -> None:
    ax.scatter(*[[v] for v in scene.start], marker="^", color=style.START, s=60, edgecolors="black", depthshade=False, zorder=6)
    for t in targets:
        ax.scatter([t[0]], [t[1]], [t[2]], marker="*", color=style.TARGET, s=140, edgecolors="black", depthshade=False, zorder=6)


def trajectories(scene: Scene, groups: Sequence[tuple[tuple, Sequence[Mission]]], path: Path, title: str) -> Path:
    """One column per target: the paths in 3D (top row) and from above (bottom row); with a
    single target the two views sit side by side. Paths are in solver colours."""
    n = len(groups)
    solvers = list(dict.fromkeys(m.solver for _, ms in groups for m in ms))
    rx, ry, rz = (b - a for a, b in zip(scene.region_min, scene.region_max))
    if n == 1:
        fig = _figure(12.5, 6.6)
        gs = fig.add_gridspec(1, 2, width_ratios=[1.45, 1.0], left=0.01, right=0.98, top=0.88, bottom=0.2, wspace=0.05)
        cells = [(gs[0, 0], gs[0, 1])]
    else:
        cols = min(n, 4)
        rows = (n + cols - 1) // cols
        top_h = 3.6 * ry / rx if rx else 5
        fig = _figure(4.1 * cols, rows * (3.6 + min(top_h, 7.5)) + 1.4)
        gs = fig.add_gridspec(2 * rows, cols, height_ratios=[3.6, min(top_h, 7.5)] * rows, left=0.05, right=0.98, top=0.93, bottom=0.1, hspace=0.25, wspace=0.28)
        cells = [(gs[2 * (i // cols), i % cols], gs[2 * (i // cols) + 1, i % cols]) for i in range(n)]
    for i, ((target, missions), (c3, ctop)) in enumerate(zip(groups, cells)):
        ax3 = fig.add_subplot(c3, projection="3d")
        style.draw_3d(ax3, scene, tag_labels=n == 1, zoom=1.2 if n == 1 else 1.35)
        _markers_3d(ax3, scene, [target])
        ax = fig.add_subplot(ctop)
        style.draw_top(ax, scene, labels=True, tag_labels=True)
        _markers_top(ax, scene, [target])
        route = scene.route(target)
        if len(route):
            ax3.plot(route[:, 0], route[:, 1], route[:, 2], color=style.ROUTE, lw=1.2, ls="--", zorder=9)
            ax.plot(route[:, 0], route[:, 1], color=style.ROUTE, lw=1.2, ls="--", zorder=5.4)
        lines, altitude = [], None
        for m in missions:
            c = style.solver_colour(m.solver, solvers)
            _path_3d(ax3, scene, m, c)
            altitude = _path_top(ax, scene, m, c)
            _end_marks_top(ax, scene, m, c)
            lines.append(f"{m.solver}: {outcomes.label(m.outcome)} at {m.record['flight_time']:.1f} s")
        if altitude is not None:
            fig.colorbar(altitude, ax=ax, shrink=0.8, pad=0.02).set_label("altitude (m)", fontsize=8)
        letter = f"({LETTERS[i]}) " if n > 1 else ""
        head = f"{letter}target {style.fmt_point(target)}"
        ax3.set_title("3D view" if n == 1 else head, fontsize=10)
        if n > 1:
            ax.set_title("\n".join(lines), fontsize=8)
        else:
            ax.set_title("top view\n" + "\n".join(lines), fontsize=9)
    handles = [Line2D([], [], color=style.solver_colour(s, solvers), lw=2, label=f"{s} path") for s in solvers]
    handles.append(Line2D([], [], color=style.ROUTE, lw=1.2, ls="--", label="geodesic route (planner's sphere)"))
    handles += style.scene_legend_handles(scene, footprint=True)
    if any(m.outcome in ("collision", "out_of_region") for _, ms in groups for m in ms):
        handles.append(Line2D([], [], marker="X", color="#555555", ls="none", ms=9, label="collision / left region"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 5), fontsize=8.5, frameon=False)
    fig.suptitle(title, fontsize=12)
    return save(fig, path)


def _window(scene: Scene, pts: np.ndarray, pad: float = 0.6, min_size: float = 2.5) -> tuple[tuple[float, float], tuple[float, float]]:
    """x and y limits around ``pts`` (padded, at least ``min_size`` wide, widened to show every
    obstacle it cuts whole), within the region."""
    lo = pts[:, :2].min(axis=0) - pad
    hi = pts[:, :2].max(axis=0) + pad
    for d in range(2):
        if hi[d] - lo[d] < min_size:
            c = (hi[d] + lo[d]) / 2
            lo[d], hi[d] = c - min_size / 2, c + min_size / 2
    for o in scene.obstacles:
        if all(o.min[d] < hi[d] and o.max[d] > lo[d] for d in range(2)):
            lo = np.minimum(lo, np.asarray(o.min[:2]) - 0.1)
            hi = np.maximum(hi, np.asarray(o.max[:2]) + 0.1)
    rlo, rhi = scene.region_min, scene.region_max
    return (max(lo[0], rlo[0] - 0.2), min(hi[0], rhi[0] + 0.2)), (max(lo[1], rlo[1] - 0.2), min(hi[1], rhi[1] + 0.2))


def _zoom(ax, scene: Scene, pts: np.ndarray, pad: float = 0.6, min_size: float = 2.5) -> None:
    xl, yl = _window(scene, pts, pad, min_size)
    ax.set_xlim(*xl)
    ax.set_ylim(*yl)


def _aspect(scene: Scene, pts: np.ndarray, pad: float = 0.6, min_size: float = 2.5) -> float:
    xl, yl = _window(scene, pts, pad, min_size)
    return (yl[1] - yl[0]) / max(xl[1] - xl[0], 1e-6)


def _spread_ellipse(ax, pts: np.ndarray, colour: str) -> None:
    """The particles' 2σ ellipse in x, y."""
    if len(pts) < 3:
        return
    cov = np.cov(pts[:, :2].T)
    if not np.all(np.isfinite(cov)):
        return
    vals, vecs = np.linalg.eigh(cov)
    vals = np.clip(vals, 1e-8, None)
    angle = float(np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1])))
    ax.add_patch(Ellipse(pts[:, :2].mean(axis=0), 4 * np.sqrt(vals[1]), 4 * np.sqrt(vals[0]), angle=angle, fill=False, ec=colour, lw=1.0, ls="--", zorder=7))


def belief_evolution(scene: Scene, m: Mission, path: Path) -> Path:
    """Figure 5: the belief (UAV particles blue, target particles red) at the start, midway, when a
    tag was read and at the last action, over the scene seen from above."""
    steps = m.chosen_steps()
    n = max(len(steps), 1)
    # One common window: the path, the particles shown and the target.
    pts = [m.true[:, :2], np.asarray([scene.start[:2], m.target[:2]])]
    for k, _ in steps:
        u, t = m.belief(k)
        pts += [u[:, :2], t[:, :2]]
    pts = np.vstack([p for p in pts if len(p)])
    panel_w = 3.3
    panel_h = panel_w * float(np.clip(_aspect(scene, pts), 0.45, 2.4))
    width, height = (panel_w + 0.75) * n + 0.4, panel_h + 1.95
    fig = _figure(width, height)
    axes = fig.subplots(1, n, squeeze=False)[0]
    fig.subplots_adjust(left=0.55 / width, right=1 - 0.15 / width, top=1 - 1.25 / height, bottom=0.75 / height, wspace=0.75 / (panel_w + 0.0))
    for i, (ax, (k, label)) in enumerate(zip(axes, steps)):
        style.draw_top(ax, scene, labels=False, faint=True, tag_labels=True)
        rec = m.records[k]
        uav, tgt = m.belief(k)
        t0 = rec["time"]
        upto = m.t <= t0 + 1e-9
        ax.plot(m.true[upto, 0], m.true[upto, 1], color="#666666", lw=1.2, zorder=5)
        ax.scatter(tgt[:, 0], tgt[:, 1], s=5, color=style.TARGET_PARTICLES, alpha=0.6, lw=0, zorder=6)
        ax.scatter(uav[:, 0], uav[:, 1], s=5, color=style.UAV_PARTICLES, alpha=0.6, lw=0, zorder=6)
        _spread_ellipse(ax, uav, style.UAV_PARTICLES)
        last = k == len(m.records) - 1
        pose = m.step_pose(k)
        if last:
            # The mission ends with this action: the path to the end, the final pose and footprint.
            end = m.end_pose
            ax.plot(m.true[:, 0], m.true[:, 1], color="#666666", lw=1.2, ls=":", zorder=5)
            ax.add_patch(style.footprint_patch(scene.footprint(end, m.target), zorder=7))
            ax.plot(end[0], end[1], marker=(3, 0, np.degrees(end[3]) - 90), ms=9, mfc="white", mec="black", ls="none", zorder=8)
        else:
            ax.add_patch(style.footprint_patch(scene.footprint(pose, m.target), zorder=7))
        ax.plot(pose[0], pose[1], marker=(3, 0, np.degrees(pose[3]) - 90), ms=9, color="black", ls="none", zorder=8)
        ax.plot(*m.target[:2], marker="*", color=style.TARGET, ms=12, mec="black", ls="none", zorder=8)
        _zoom(ax, scene, pts)
        spread = m.belief_spread(k)
        action = rec.get("action_name", "")
        ax.set_title(f"({LETTERS[i]}) {label}\nstep {k}, t = {t0:.1f} s, next: {action}\nUAV spread {spread:.2f} m, z = {pose[2]:.2f} m", fontsize=8.5)
        ax.tick_params(labelsize=7)
    handles = [
        Line2D([], [], marker="o", color=style.UAV_PARTICLES, ls="none", ms=4, label="UAV particles (2σ dashed)"),
        Line2D([], [], marker="o", color=style.TARGET_PARTICLES, ls="none", ms=4, label="target particles"),
        Line2D([], [], marker="^", color="black", ls="none", ms=7, label="true UAV pose"),
        Line2D([], [], marker="^", mfc="white", mec="black", ls="none", ms=7, label="final pose"),
        Line2D([], [], color="#666666", lw=1.2, label="path so far"),
        Patch(fill=False, ec=style.FOOTPRINT, lw=1.6, label="camera footprint"),
        Line2D([], [], marker="*", color=style.TARGET, ls="none", ms=10, mec="black", label="true target"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=min(7, 2 * n + 1), fontsize=8, frameon=False)
    fig.suptitle(f"Belief evolution — {m.record['scenario']}, {m.label}, seed {m.record['seed']}", fontsize=11, y=1 - 0.08 / height, va="top")
    return save(fig, path)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs of True as (first, last) index pairs."""
    out, start = [], None
    for i, v in enumerate(mask):
        if v and start is None:
            start = i
        if not v and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def estimate_vs_truth(scene: Scene, m: Mission, path: Path) -> Path:
    """Figure 8: the on-board estimate (red) against the true path (black) from above, with the
    samples where an AR tag was in view (and reset the estimate) marked; and the horizontal
    error over time beside the belief's spread."""
    pts = np.vstack([m.true[:, :2], m.est[:, :2], np.asarray([m.target[:2]])])
    panel_h = 4.3
    panel_w = float(np.clip(panel_h / _aspect(scene, pts, 0.5, 2.0), 2.6, 7.0))
    width = panel_w + 7.6
    fig = _figure(width, 6.2)
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [panel_w, 6.4]})
    fig.subplots_adjust(left=0.7 / width, right=1 - 0.2 / width, top=0.86, bottom=0.24, wspace=1.0 / 6.5)
    style.draw_top(ax, scene, labels=True, faint=True)
    ax.plot(m.true[:, 0], m.true[:, 1], color=style.TRUE_PATH, lw=1.8, label="true path (simulator)", zorder=5)
    ax.plot(m.est[:, 0], m.est[:, 1], color=style.EST_PATH, lw=1.5, ls="--", label="on-board estimate", zorder=6)
    seen = np.zeros(len(m.t), dtype=bool)
    seen[m.tag_samples] = True
    spans = _runs(seen)
    for j, (a, b) in enumerate(spans):
        ax.plot(m.est[a : b + 1, 0], m.est[a : b + 1, 1], ls="none", marker="o", ms=4, color=style.TAG, zorder=7, label="tag in view: estimate reset" if j == 0 else None)
        # The correction: from the estimate just before the tag came into view to the fix.
        if a > 0:
            ax.annotate("", xy=m.est[a, :2], xytext=m.est[a - 1, :2], arrowprops=dict(arrowstyle="->", color=style.TAG, lw=1.5), zorder=8)
        tag = m.visible_tags[a]
        ax.annotate(f"tag {tag} fix\nt = {m.t[a]:.1f} s", m.est[a, :2], xytext=(10, -4), textcoords="offset points", fontsize=7.5, color=style.TAG, va="top",
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8), zorder=9)
    ax.plot(*scene.start[:2], marker="^", color=style.START, ms=8, mec="black", ls="none", zorder=8, label="start")
    ax.plot(*m.target[:2], marker="*", color=style.TARGET, ms=12, mec="black", ls="none", zorder=8, label="true target")
    _zoom(ax, scene, pts, pad=0.5, min_size=2.0)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, frameon=False)
    ax.set_title("(a) estimated versus true path, from above", fontsize=10)

    err = np.hypot(m.est[:, 0] - m.true[:, 0], m.est[:, 1] - m.true[:, 1])
    ax2.plot(m.t, err, color="black", lw=1.5, label="|estimate − truth| in x, y")
    ax2.plot(m.t, np.abs(m.est[:, 2] - m.true[:, 2]), color="#888888", lw=1.0, label="|estimate − truth| in z")
    ks = [k for k in range(len(m.records))]
    ax2.step([m.records[k]["time"] for k in ks], [m.belief_spread(k) for k in ks], where="post", color=style.UAV_PARTICLES, lw=1.2, label="belief spread of the UAV particles")
    for j, (a, b) in enumerate(spans):
        ax2.axvspan(m.t[a] - 0.05, m.t[b] + 0.05, color=style.TAG, alpha=0.18, lw=0, label="AR tag in view" if j == 0 else None)
    for j, e in enumerate(m.record.get("events", [])):
        ax2.axvline(e["time"], color=style.EVENT, lw=1.2, ls="-.", label="runtime event (hover fallback, planner late)" if j == 0 else None)
        ax2.text(e["time"], 0.97, f" {e['kind']}", transform=ax2.get_xaxis_transform(), fontsize=7.5, va="top", rotation=90, color=style.EVENT)
    ax2.axvline(0.0, color="#999999", lw=0.8, ls=":")
    ax2.text(0.0, 1.0, " hover ends", transform=ax2.get_xaxis_transform(), fontsize=7.5, va="top", color="#777777")
    ax2.set_xlabel("flight time (s) (negative: take-off hover)")
    ax2.set_ylabel("m")
    ax2.set_ylim(bottom=0)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, frameon=False)
    fixes = m.record.get("tag_fixes", 0)
    ax2.set_title(f"(b) position error and belief spread\nfinal error {err[-1] if len(err) else 0:.2f} m, largest {err.max() if len(err) else 0:.2f} m; {fixes} tag fixes (100 Hz readings)", fontsize=10)
    fig.suptitle(f"On-board estimate versus truth — {m.record['scenario']}, {m.label}, seed {m.record['seed']}", fontsize=11)
    return save(fig, path)


def outcome_rates(ev: Evaluation, path: Path) -> Path:
    """Stacked bars per target (solvers side by side): the share of runs that detected the
    target, collided, left the region or timed out; Table 3's real-flight success beside them."""
    targets, solvers = ev.targets, ev.solvers
    obstacles = len(ev.scene.obstacles)
    width = 0.8 / max(len(solvers), 1)
    fig = _figure(max(7.5, 2.2 + 1.7 * len(targets) * max(1, len(solvers)) / 1.5), 4.8)
    ax = fig.add_subplot()
    kinds = [k for k in SUMMARISED if k.always_drawn or any(row.get(k.rate) for row in ev.rows)]
    labelled = set()
    ticks, ticklabels = [], []
    for row in ev.rows:
        ti, si = targets.index(tuple(row["target"])), solvers.index(row["solver"])
        x = ti + (si - (len(solvers) - 1) / 2) * width
        bottom = 0.0
        for kind in kinds:
            v = 100 * (row.get(kind.rate) or 0.0)
            ax.bar(x, v, bottom=bottom, width=width * 0.85, color=kind.colour, ec=style.solver_colour(row["solver"], solvers), lw=1.2)
            bottom += v
        ax.text(x, 104, f"{100 * row['success_rate']:.0f}%\nn={row['runs']}", ha="center", va="bottom", fontsize=7.5)
        ticks.append(x)
        ticklabels.append(row["solver"])
        ref = paper_row(row["solver"], row["target"], obstacles)
        if ref:
            ax.plot(x, ref["success_real"], marker="D", color="white", mec="black", mew=1.5, ms=7, ls="none", zorder=5)
            labelled.add("paper")
    ax.set_xticks(ticks, ticklabels, fontsize=8)
    for ti, t in enumerate(targets):
        ax.text(ti, -0.13, f"target {style.fmt_point(t)}", transform=ax.get_xaxis_transform(), ha="center", va="top", fontsize=8.5)
    ax.set_xlim(-0.6, len(targets) - 0.4)
    ax.set_ylabel("runs (%)")
    ax.set_ylim(0, 122)
    ax.set_yticks(range(0, 101, 20))
    ax.set_title(f"Outcomes per solver and target — {ev.scene.name}", fontsize=11)
    handles = [Patch(fc=k.colour, ec="none", label=k.label) for k in kinds]
    handles += [Patch(fc="white", ec=style.solver_colour(sv, solvers), lw=1.5, label=f"edge: {sv}") for sv in solvers]
    if "paper" in labelled:
        handles.append(Line2D([], [], marker="D", color="white", mec="black", mew=1.5, ms=7, ls="none", label="paper: real-flight success\n(Table 3)"))
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.subplots_adjust(left=0.08, right=0.78, top=0.9, bottom=0.2)
    return save(fig, path)


def flight_times(ev: Evaluation, path: Path) -> Path:
    """Distribution of the flight time to detection (successful runs) per target, solvers side by
    side; the paper's Table 3 times where it has the row."""
    targets, solvers = ev.targets, ev.solvers
    fig = _figure(max(7.5, 2.2 + 1.7 * len(targets) * max(1, len(solvers)) / 1.5), 4.6)
    ax = fig.add_subplot()
    width = 0.8 / max(len(solvers), 1)
    rng = np.random.default_rng(0)
    labelled = set()
    for ti, target in enumerate(targets):
        for si, solver in enumerate(solvers):
            xpos = ti + (si - (len(solvers) - 1) / 2) * width
            c = style.solver_colour(solver, solvers)
            times = [r["flight_time"] for r in ev.runs_of(solver, ti) if r["outcome"] == "detected"]
            if times:
                bp = ax.boxplot([times], positions=[xpos], widths=width * 0.7, patch_artist=True, showfliers=False, manage_ticks=False)
                for b in bp["boxes"]:
                    b.set(facecolor=c, alpha=0.25, edgecolor=c)
                for part in ("whiskers", "caps", "medians"):
                    for line in bp[part]:
                        line.set(color=c)
                ax.scatter(xpos + rng.uniform(-width * 0.25, width * 0.25, len(times)), times, s=9, color=c, alpha=0.7, lw=0, zorder=3, label=solver if solver not in labelled else None)
                labelled.add(solver)
            else:
                ax.text(xpos, 0.5, "no success", rotation=90, ha="center", va="bottom", fontsize=7, color=c)
            ref = paper_row(solver, target, len(ev.scene.obstacles))
            if ref:
                ax.plot(xpos, ref["time_sim"], marker="D", color=c, mec="black", ms=8, ls="none", zorder=4, label="paper, simulation (Table 3)" if "sim" not in labelled else None)
                ax.plot(xpos, ref["time_real"], marker="s", color="white", mec=c, mew=1.6, ms=8, ls="none", zorder=4, label="paper, real flight (Table 3)" if "real" not in labelled else None)
                labelled |= {"sim", "real"}
    ax.set_xticks(range(len(targets)), [f"target {style.fmt_point(t)}" for t in targets], fontsize=8.5)
    ax.set_ylabel("flight time to detection (s)")
    ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(f"Flight time to the target (successful runs) — {ev.scene.name}", fontsize=11)
    fig.subplots_adjust(left=0.08, right=0.78, top=0.9, bottom=0.14)
    return save(fig, path)


def scenario_figure(scene: Scene, path: Path) -> Path:
    """A scenario before it is flown (``ubnav scenario draw``): the room in 3D and from above,
    obstacles, AR tags, the start and each target location with its prior's 2σ ellipse."""
    d = json.loads(scene.scenario.to_json())
    sd = d["target"]["sd"]
    fig = _figure(12.5, 6.6)
    gs = fig.add_gridspec(1, 2, width_ratios=[1.45, 1.0], left=0.01, right=0.98, top=0.88, bottom=0.2, wspace=0.05)
    ax3 = fig.add_subplot(gs[0, 0], projection="3d")
    style.draw_3d(ax3, scene)
    _markers_3d(ax3, scene, scene.target_locations)
    ax = fig.add_subplot(gs[0, 1])
    style.draw_top(ax, scene)
    _markers_top(ax, scene, scene.target_locations)
    for i, t in enumerate(scene.target_locations):
        ax.add_patch(Ellipse(t[:2], 4 * sd[0], 4 * sd[1], fill=False, ec=style.TARGET, lw=1.0, ls="--", zorder=7))
        ax.annotate(f"T{i}", t[:2], xytext=(6, 6), textcoords="offset points", fontsize=8, zorder=8)
    ax3.set_title("3D view", fontsize=10)
    ax.set_title("top view", fontsize=10)
    handles = [h for h in style.scene_legend_handles(scene, footprint=False) if h.get_label() != "target (true)"]
    handles.append(Line2D([], [], marker="*", color=style.TARGET, ls="none", ms=12, mec="black", label="target locations T0, T1, …"))
    handles.append(Patch(fill=False, ec=style.TARGET, ls="--", label=f"target prior (2σ: ±{2 * sd[0]:g} m × ±{2 * sd[1]:g} m)"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 4), fontsize=8.5, frameon=False)
    fig.suptitle(f"{scene.name} — {d['scenario'].get('description', '')}".rstrip(" —"), fontsize=12)
    return save(fig, path)
