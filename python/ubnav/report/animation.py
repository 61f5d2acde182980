"""A mission as an animation: the vehicle from above with its particle clouds, the camera
footprint and the action being flown, beside its altitude over time. GIF (Pillow) always
works; MP4 needs an ``ffmpeg`` on PATH."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from PIL import Image

from ubnav.report import style
from ubnav.report.data import Mission, ReportError, Scene
from ubnav.report.figures import _aspect, _zoom

FORMATS = ("gif", "mp4")


def frame_samples(m: Mission, max_frames: int) -> np.ndarray:
    """Trajectory samples shown: the flight (from the end of the hover), evenly thinned to at
    most ``max_frames``, always with the last sample."""
    idx = m.flight
    if len(idx) <= max_frames:
        return idx
    pick = np.unique(np.round(np.linspace(0, len(idx) - 1, max_frames)).astype(int))
    return idx[pick]


def step_at(m: Mission, t: float) -> int:
    """The record (action) in force at flight time ``t``."""
    k = 0
    for i, r in enumerate(m.records):
        if r["time"] <= t + 1e-9:
            k = i
    return k


def mission_animation(scene: Scene, m: Mission, path: Path, *, fmt: str = "gif", max_frames: int = 60, dpi: int = 72, hold: int = 6) -> Path:
    """Writes the animation to ``path`` (its suffix is set from ``fmt``). At most ``max_frames``
    frames, the last one held ``hold`` frames longer."""
    if fmt not in FORMATS:
        raise ReportError(f"animation format {fmt!r}: use one of {', '.join(FORMATS)}")
    if fmt == "mp4" and not shutil.which("ffmpeg"):
        raise ReportError("an MP4 animation needs ffmpeg on PATH (Debian: apt-get install ffmpeg); use --animation gif")
    if not m.records or not len(m.true):
        raise ReportError(f"{m.path}: the mission has no steps to animate")
    path = path.with_suffix("." + fmt)
    samples = frame_samples(m, max(2, max_frames - hold))

    # The top view at equal scale sets the width: 4.5 in high, as wide as the window needs.
    shown = np.vstack([m.belief(k)[0][:, :2] for k in range(len(m.records))] + [m.belief(0)[1][:, :2], m.true[:, :2], np.asarray([m.target[:2]])])
    top_h = 4.5
    top_w = float(np.clip(top_h / _aspect(scene, shown, 0.5), 2.6, 8.0))
    alt_w = 3.6
    width, height = top_w + alt_w + 1.6, 6.0
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(1, 2, width_ratios=[top_w, alt_w], left=0.75 / width, right=1 - 0.15 / width, top=0.9, bottom=0.9 / height + 0.1, wspace=0.7 / ((top_w + alt_w) / 2))
    ax = fig.add_subplot(gs[0, 0])
    style.draw_top(ax, scene, labels=True, faint=True)
    all_uav = shown
    _zoom(ax, scene, all_uav, pad=0.5)
    ax.plot(*m.target[:2], marker="*", color=style.TARGET, ms=14, mec="black", ls="none", zorder=8)
    ax.plot(m.true[m.flight, 0], m.true[m.flight, 1], color="#bbbbbb", lw=1.0, zorder=4)
    path_line, = ax.plot([], [], color=style.solver_colour(m.solver), lw=2.0, zorder=5)
    tgt_sc = ax.scatter([], [], s=6, color=style.TARGET_PARTICLES, alpha=0.6, lw=0, zorder=6)
    uav_sc = ax.scatter([], [], s=6, color=style.UAV_PARTICLES, alpha=0.6, lw=0, zorder=6)
    foot = style.footprint_patch(np.zeros((4, 2)), zorder=7)
    ax.add_patch(foot)
    est_mk, = ax.plot([], [], marker="o", mfc="none", mec=style.EST_PATH, ms=8, mew=1.5, ls="none", zorder=8)
    veh, = ax.plot([], [], marker="^", color="black", ms=10, ls="none", zorder=9)
    title = fig.suptitle("", fontsize=10)

    az = fig.add_subplot(gs[0, 1])
    ft = m.t[m.flight]
    az.plot(ft, m.true[m.flight, 2], color="#bbbbbb", lw=1.0)
    for o in scene.obstacles:
        if not scene.is_tall(o):
            az.axhline(o.max[2] + scene.collision_radius, color=style.LOW, lw=1.0, ls="--")
    if any(not scene.is_tall(o) for o in scene.obstacles):
        az.text(ft[0], max(o.max[2] for o in scene.obstacles if not scene.is_tall(o)) + scene.collision_radius, " clears low obstacles", fontsize=8, va="bottom", color="#a0762a")
    alt_line, = az.plot([], [], color=style.solver_colour(m.solver), lw=2.0)
    alt_est, = az.plot([], [], color=style.EST_PATH, lw=1.0, ls="--")
    cursor = az.axvline(0.0, color="black", lw=0.8)
    az.set_xlim(min(ft[0], 0.0), ft[-1] + 0.5)
    az.set_ylim(0.0, scene.region_max[2])
    az.set_xlabel("flight time (s)")
    az.set_ylabel("altitude z (m)")
    az.grid(alpha=0.3)
    az.set_title("altitude", fontsize=10)
    handles = [
        Line2D([], [], marker="^", color="black", ls="none", ms=8, label="vehicle (true)"),
        Line2D([], [], marker="o", mfc="none", mec=style.EST_PATH, ls="none", ms=8, label="on-board estimate"),
        Line2D([], [], marker="o", color=style.UAV_PARTICLES, ls="none", ms=4, label="UAV particles"),
        Line2D([], [], marker="o", color=style.TARGET_PARTICLES, ls="none", ms=4, label="target particles"),
        Patch(fill=False, ec=style.FOOTPRINT, lw=1.6, label="camera footprint"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=5 if width > 9 else 3, fontsize=8, frameon=False)

    dynamic = [path_line, tgt_sc, uav_sc, foot, est_mk, veh, alt_line, alt_est, cursor]
    for a in dynamic + [title]:
        a.set_animated(True)
    # Blitting: the scene is drawn once; each frame restores it and draws only what moves.
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def draw(i: int) -> np.ndarray:
        t = m.t[i]
        k = step_at(m, t)
        uav, tgt = m.belief(k)
        upto = m.flight[m.flight <= i]
        path_line.set_data(m.true[upto, 0], m.true[upto, 1])
        uav_sc.set_offsets(uav[:, :2] if len(uav) else np.zeros((0, 2)))
        tgt_sc.set_offsets(tgt[:, :2] if len(tgt) else np.zeros((0, 2)))
        foot.set_xy(scene.footprint(m.true[i], m.target))
        veh.set_data([m.true[i, 0]], [m.true[i, 1]])
        veh.set_marker((3, 0, np.degrees(m.true[i, 3]) - 90))
        est_mk.set_data([m.est[i, 0]], [m.est[i, 1]])
        alt_line.set_data(m.t[upto], m.true[upto, 2])
        alt_est.set_data(m.t[upto], m.est[upto, 2])
        cursor.set_xdata([t, t])
        tag = m.visible_tags[i]
        action = m.records[k]["action_name"]
        last = i == len(m.t) - 1
        status = f"  —  {m.outcome}" if last else (f"  —  tag {tag} in view" if tag is not None else "")
        title.set_text(f"{m.record['scenario']}, {m.solver}: t = {t:4.1f} s, step {k}, action: {action}{status}")
        canvas.restore_region(background)
        for a in dynamic:
            a.axes.draw_artist(a)
        fig.draw_artist(title)
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    frames = [draw(int(i)) for i in samples]
    if fmt == "gif":
        images = [Image.fromarray(f) for f in frames]
        # One palette for all frames (from the last, which shows the most), so colours do not flicker.
        palette = images[-1].quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        pal = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
        durations = [125] * (len(pal) - 1) + [125 * (hold + 1)]
        pal[0].save(path, save_all=True, append_images=pal[1:], duration=durations, loop=0, optimize=False)
    else:
        h, w, _ = frames[0].shape
        cmd = [shutil.which("ffmpeg"), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", "8", "-i", "-",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", "-vcodec", "libx264", str(path)]
        data = b"".join(f.tobytes() for f in frames + [frames[-1]] * hold)
        proc = subprocess.run(cmd, input=data, capture_output=True)
        if proc.returncode != 0:
            raise ReportError(f"ffmpeg could not write {path}: {proc.stderr.decode(errors='replace').strip()[:300]}")
    return path
