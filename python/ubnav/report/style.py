"""Colours and drawing of the scene (flying region, obstacles, tags, start, targets) shared by
the static figures and the animation. Matplotlib's object API only (no pyplot): headless, and
safe to use from several threads."""

from __future__ import annotations

import matplotlib.colors
import numpy as np
from matplotlib.patches import Polygon, Rectangle

from ubnav.report.data import Obstacle, Scene, Tag

# The paper draws POMCP in red and ABT in black (Figures 6, 7, 9, 10).
SOLVER_COLOURS = {"pomcp": "#d62728", "abt": "#111111"}
OTHER_COLOURS = ["#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
TALL = "#52667d"  # reaches the ceiling: must be flown around
LOW = "#e2b25c"  # can be flown over
TAG = "#8e24aa"
UAV_PARTICLES = "#1f5fbf"
TARGET_PARTICLES = "#e41a1c"
START = "#2ca02c"
TARGET = "#ff7f0e"
FOOTPRINT = "#009e73"
ROUTE = "#1f77b4"  # the geodesic route the planner is guided along
TRUE_PATH = "#111111"
EST_PATH = "#d62728"  # Figure 8: on-board estimate red, VICON (here: the simulator's truth) black
EVENT = "#8b4513"  # runtime events (hover fallback, planner late)
TAG_SIZE = 0.3  # drawn edge of an AR tag (m); the scenario format does not give one


def solver_colour(solver: str, solvers: list[str] | None = None) -> str:
    if solver in SOLVER_COLOURS:
        return SOLVER_COLOURS[solver]
    others = [s for s in (solvers or [solver]) if s not in SOLVER_COLOURS]
    i = others.index(solver) if solver in others else 0
    return OTHER_COLOURS[i % len(OTHER_COLOURS)]


def fmt_point(p) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def obstacle_colour(scene: Scene, o: Obstacle) -> str:
    return TALL if scene.is_tall(o) else LOW


def tag_segment(tag: Tag) -> np.ndarray:
    """The tag's horizontal extent on its face, as two (x, y) points."""
    cx, cy, _ = tag.center
    h = TAG_SIZE / 2
    if tag.face[1] == "x":
        return np.array([[cx, cy - h], [cx, cy + h]])
    return np.array([[cx - h, cy], [cx + h, cy]])


def tag_square(tag: Tag, offset: float = 0.015) -> np.ndarray:
    """The tag's square on its face (4×3), just outside the face."""
    cx, cy, cz = tag.center
    nx, ny = tag.normal
    cx, cy = cx + nx * offset, cy + ny * offset
    h = TAG_SIZE / 2
    if tag.face[1] == "x":
        return np.array([[cx, cy - h, cz - h], [cx, cy + h, cz - h], [cx, cy + h, cz + h], [cx, cy - h, cz + h]])
    return np.array([[cx - h, cy, cz - h], [cx + h, cy, cz - h], [cx + h, cy, cz + h], [cx - h, cy, cz + h]])


def box_faces(lo, hi) -> list[np.ndarray]:
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    idx = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    return [v[i] for i in idx]


def box_edges(lo, hi) -> list[np.ndarray]:
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    c = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    pairs = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
    return [c[[a, b]] for a, b in pairs]


def draw_top(ax, scene: Scene, *, labels: bool = True, faint: bool = False, tag_labels: bool = True) -> None:
    """The flying region, obstacles (filled by kind, with their height), tags and the start, seen from above."""
    lo, hi = scene.region_min, scene.region_max
    ax.add_patch(Rectangle(lo[:2], hi[0] - lo[0], hi[1] - lo[1], fill=False, ls="--", lw=1.0, ec="#777777", zorder=1))
    alpha = 0.35 if faint else 0.75
    for o in scene.obstacles:
        tall = scene.is_tall(o)
        ax.add_patch(
            Rectangle(o.min[:2], o.max[0] - o.min[0], o.max[1] - o.min[1], fc=obstacle_colour(scene, o), ec="#333333", lw=0.8, alpha=alpha, hatch=None if tall else "//", zorder=2)
        )
        if labels:
            cx, cy = (o.min[0] + o.max[0]) / 2, (o.min[1] + o.max[1]) / 2
            wide = o.max[0] - o.min[0] >= 0.25 * len(o.name) * 0.45
            text = f"{o.name}\n{o.max[2]:g} m" if wide else f"{o.max[2]:g} m"
            ax.text(cx, cy, text, ha="center", va="center", fontsize=6, color="white" if tall else "#222222", zorder=3, clip_on=True)
        for t in o.tags:
            seg = tag_segment(t)
            ax.plot(seg[:, 0], seg[:, 1], color=TAG, lw=4, solid_capstyle="butt", zorder=4)
            if tag_labels:
                nx, ny = t.normal
                ax.text(t.center[0] + nx * 0.25, t.center[1] + ny * 0.25, f"tag {t.id}", color=TAG, fontsize=6.5, ha="center", va="center", zorder=4, clip_on=True)
    ax.set_xlim(lo[0] - 0.2, hi[0] + 0.2)
    ax.set_ylim(lo[1] - 0.2, hi[1] + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_3d(ax, scene: Scene, *, tag_labels: bool = True, zoom: float = 1.12) -> None:
    """The region's wireframe, obstacles as shaded boxes (kind by colour), tags as squares on their faces."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    lo, hi = scene.region_min, scene.region_max
    # Drawn in the order added (matplotlib's 3D depth sorting hides paths behind transparent
    # faces): the scene first, then whatever the caller adds on top.
    ax.computed_zorder = False
    ax.add_collection3d(Line3DCollection(box_edges(lo, hi), colors="#999999", linewidths=0.6, linestyles="--", zorder=0))
    floor = np.array([[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]], [lo[0], hi[1], lo[2]]])
    ax.add_collection3d(Poly3DCollection([floor], facecolors="#eeeeee", edgecolors="none", alpha=0.7, zorder=0))
    # Far obstacles first, so nearer ones are drawn over them.
    order = sorted(scene.obstacles, key=lambda o: 0.53 * (o.min[0] + o.max[0]) - 0.85 * (o.max[1] + o.min[1]))
    for o in order:
        faces = box_faces(o.min, o.max)
        shade = [0.9, 1.0, 0.75, 0.85, 0.7, 0.8]  # bottom, top, -y, +x, +y, -x: a little light from above
        base = np.asarray(matplotlib.colors.to_rgb(obstacle_colour(scene, o)))
        colours = [(*np.clip(base * f + (1 - f) * 0.15, 0, 1), 0.5 if scene.is_tall(o) else 0.7) for f in shade]
        ax.add_collection3d(Poly3DCollection(faces, facecolors=colours, edgecolors="#333333", linewidths=0.5, zorder=1))
        for t in o.tags:
            ax.add_collection3d(Poly3DCollection([tag_square(t, 0.03)], facecolors=TAG, edgecolors="white", linewidths=0.5, alpha=1.0, zorder=2))
            if tag_labels:
                nx, ny = t.normal
                ax.text(t.center[0] + nx * 0.35, t.center[1] + ny * 0.35, t.center[2] + TAG_SIZE, f"tag {t.id}", color=TAG, fontsize=6.5, zorder=3)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]), zoom=zoom)
    ax.set_zticks([z for z in np.arange(0.0, hi[2] + 1e-9, 1.0 if hi[2] - lo[2] > 1.5 else 0.5) if z >= lo[2]])
    ax.set_xlabel("x (m)", labelpad=2)
    ax.set_ylabel("y (m)", labelpad=2)
    ax.set_zlabel("z (m)", labelpad=0)
    ax.tick_params(labelsize=7, pad=0)
    ax.view_init(elev=28, azim=-58)


def footprint_patch(corners: np.ndarray, **kw) -> Polygon:
    return Polygon(corners, closed=True, fill=False, ec=FOOTPRINT, lw=kw.pop("lw", 1.6), **kw)


def scene_legend_handles(scene: Scene, *, footprint: bool = True) -> list:
    """Proxy artists naming the scene's items (only the kinds it has)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    h = []
    if any(scene.is_tall(o) for o in scene.obstacles):
        h.append(Patch(fc=TALL, ec="#333333", alpha=0.75, label="tall obstacle (to the ceiling)"))
    lows = [o for o in scene.obstacles if not scene.is_tall(o)]
    if lows:
        tops = sorted({round(o.max[2], 2) for o in lows})
        h.append(Patch(fc=LOW, ec="#333333", alpha=0.75, hatch="//", label=f"low obstacle (top {', '.join(f'{t:g}' for t in tops)} m)"))
    if scene.tags:
        h.append(Line2D([], [], color=TAG, lw=4, label="AR tag (on its face)"))
    h.append(Line2D([], [], marker="^", color=START, ls="none", ms=8, mec="black", label="start"))
    h.append(Line2D([], [], marker="*", color=TARGET, ls="none", ms=12, mec="black", label="target (true)"))
    if footprint:
        h.append(Patch(fill=False, ec=FOOTPRINT, lw=1.6, label="camera footprint"))
    return h
