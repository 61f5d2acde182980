"""The interactive report: one self-contained HTML file (plotly.js, the figures and the animation
embedded; no network needed) with the 3D scene and a top view driven by one step slider."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from plotly.offline import get_plotlyjs
from plotly.subplots import make_subplots

from ubnav.report import style
from ubnav.report.data import Mission, Scene


def _box_mesh(lo, hi, colour: str, name: str, opacity: float) -> go.Mesh3d:
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    x = [x0, x1, x1, x0, x0, x1, x1, x0]
    y = [y0, y0, y1, y1, y0, y0, y1, y1]
    z = [z0, z0, z0, z0, z1, z1, z1, z1]
    i = [0, 0, 4, 4, 0, 0, 1, 1, 2, 2, 3, 3]
    j = [1, 2, 5, 6, 1, 5, 2, 6, 3, 7, 0, 4]
    k = [2, 3, 6, 7, 5, 4, 6, 5, 7, 6, 4, 7]
    return go.Mesh3d(x=x, y=y, z=z, i=i, j=j, k=k, color=colour, opacity=opacity, flatshading=True, name=name, hovertext=name, hoverinfo="text", showlegend=False)


def _lines3d(segments: Sequence[np.ndarray]) -> tuple[list, list, list]:
    xs, ys, zs = [], [], []
    for s in segments:
        xs += list(s[:, 0]) + [None]
        ys += list(s[:, 1]) + [None]
        zs += list(s[:, 2]) + [None]
    return xs, ys, zs


def _ring(corners: np.ndarray) -> np.ndarray:
    return np.vstack([corners, corners[:1]])


def _r(a) -> list:
    """Rounded to the millimetre, to keep the page small."""
    return np.round(np.asarray(a, dtype=float), 3).tolist()


def step_states(scene: Scene, m: Mission) -> list[dict]:
    """What the slider shows at each step: the pose when action k started (and the final pose
    after the last one), the belief then, the footprint, the path so far. A mission that ended
    before its first action has only its end: the start pose, no belief, no path."""
    out = []
    n = len(m.records)
    no_belief = (np.zeros((0, 3)), np.zeros((0, 3)))
    for k in range(n + 1):
        last = k == n
        rec = m.records[min(k, n - 1)] if n else None
        pose = m.step_pose(k)
        est = m.step_pose(k, "est")
        uav, tgt = m.belief(min(k, n - 1)) if n else no_belief
        upto = np.ones(len(m.t), dtype=bool) if last else m.t <= rec["time"] + 1e-9
        t = m.record["flight_time"] if last else rec["time"]
        tag = None
        if len(m.t):
            tag = m.visible_tags[int(np.argmin(np.abs(m.t - t)))]
        if last:
            label = "end"
            text = f"t = {t:.1f} s — end of the mission: {m.outcome}" if n else f"the mission ended before its first action: {m.outcome}"
        else:
            label = str(k)
            text = f"step {k}, t = {t:.1f} s — next action: {rec['action_name']}; belief: {rec['belief'].get('particles', len(uav))} particles, UAV spread {m.belief_spread(k):.2f} m"
        if tag is not None:
            text += f"; tag {tag} in view"
        out.append({"pose": pose, "est": est, "uav": uav, "tgt": tgt, "path": m.true[upto], "foot": _ring(scene.footprint(pose, m.target)), "label": label, "text": text})
    return out


def interactive_figure(scene: Scene, m: Mission) -> dict:
    """The 3D scene and the top view with a step slider, as a plotly figure dict (with frames)."""
    fig = make_subplots(rows=1, cols=2, column_widths=[0.6, 0.4], specs=[[{"type": "scene"}, {"type": "xy"}]], horizontal_spacing=0.06)
    lo, hi = scene.region_min, scene.region_max
    # Static: region, obstacles, tags, start, target, the whole path faint.
    fig.add_trace(go.Scatter3d(**dict(zip("xyz", _lines3d(style.box_edges(lo, hi)))), mode="lines", line=dict(color="#999999", width=2, dash="dash"), name="flying region", hoverinfo="skip"), row=1, col=1)
    tall_seen = low_seen = False
    for o in scene.obstacles:
        tall = scene.is_tall(o)
        fig.add_trace(_box_mesh(o.min, o.max, style.obstacle_colour(scene, o), f"{o.name}: {'tall' if tall else 'low'} obstacle, top {o.max[2]:g} m", 0.55), row=1, col=1)
        first = (tall and not tall_seen) or (not tall and not low_seen)
        tall_seen |= tall
        low_seen |= not tall
        # A legend entry per kind (a mesh cannot carry one).
        if first:
            fig.add_trace(go.Scatter3d(x=[None], y=[None], z=[None], mode="markers", marker=dict(size=8, color=style.obstacle_colour(scene, o), symbol="square"), name="tall obstacle (to the ceiling)" if tall else "low obstacle (can be flown over)"), row=1, col=1)
    if scene.obstacles:
        edges = [e for o in scene.obstacles for e in style.box_edges(o.min, o.max)]
        fig.add_trace(go.Scatter3d(**dict(zip("xyz", _lines3d(edges))), mode="lines", line=dict(color="#333333", width=2), hoverinfo="skip", showlegend=False), row=1, col=1)
    if scene.tags:
        sq = [style.tag_square(t, 0.02) for t in scene.tags]
        xs, ys, zs, ii, jj, kk = [], [], [], [], [], []
        for n, s in enumerate(sq):
            xs += list(s[:, 0])
            ys += list(s[:, 1])
            zs += list(s[:, 2])
            b = 4 * n
            ii += [b, b]
            jj += [b + 1, b + 2]
            kk += [b + 2, b + 3]
        fig.add_trace(go.Mesh3d(x=xs, y=ys, z=zs, i=ii, j=jj, k=kk, color=style.TAG, opacity=1.0, hoverinfo="skip", showlegend=False), row=1, col=1)
        fig.add_trace(
            go.Scatter3d(x=[t.center[0] + 0.3 * t.normal[0] for t in scene.tags], y=[t.center[1] + 0.3 * t.normal[1] for t in scene.tags], z=[t.center[2] + 0.3 for t in scene.tags], mode="text", text=[f"tag {t.id}" for t in scene.tags], textfont=dict(color=style.TAG, size=11), name="AR tags", hoverinfo="skip"),
            row=1,
            col=1,
        )
    fig.add_trace(go.Scatter3d(x=[scene.start[0]], y=[scene.start[1]], z=[scene.start[2]], mode="markers", marker=dict(size=6, color=style.START, symbol="diamond"), name="start"), row=1, col=1)
    fig.add_trace(go.Scatter3d(x=[m.target[0]], y=[m.target[1]], z=[m.target[2]], mode="markers", marker=dict(size=7, color=style.TARGET, symbol="x"), name="target (true)"), row=1, col=1)
    fig.add_trace(go.Scatter3d(x=_r(m.true[:, 0]), y=_r(m.true[:, 1]), z=_r(m.true[:, 2]), mode="lines", line=dict(color="#bbbbbb", width=3), name="whole path", hoverinfo="skip"), row=1, col=1)

    # Top view, static.
    shapes = [dict(type="rect", x0=lo[0], y0=lo[1], x1=hi[0], y1=hi[1], line=dict(color="#777777", dash="dash", width=1), xref="x", yref="y")]
    for o in scene.obstacles:
        shapes.append(dict(type="rect", x0=o.min[0], y0=o.min[1], x1=o.max[0], y1=o.max[1], fillcolor=style.obstacle_colour(scene, o), opacity=0.7, line=dict(color="#333333", width=1), xref="x", yref="y", layer="below"))
    fig.update_layout(shapes=shapes)
    if scene.obstacles:
        fig.add_trace(
            go.Scatter(x=[(o.min[0] + o.max[0]) / 2 for o in scene.obstacles], y=[(o.min[1] + o.max[1]) / 2 for o in scene.obstacles], mode="text", text=[f"{o.max[2]:g} m" for o in scene.obstacles], textfont=dict(size=10, color="#111111"), hovertext=[o.name for o in scene.obstacles], hoverinfo="text", showlegend=False),
            row=1,
            col=2,
        )
    for t in scene.tags:
        seg = style.tag_segment(t)
        fig.add_trace(go.Scatter(x=seg[:, 0], y=seg[:, 1], mode="lines", line=dict(color=style.TAG, width=6), name=f"tag {t.id}", hovertext=f"tag {t.id} on face {t.face}", hoverinfo="text", showlegend=False), row=1, col=2)
    fig.add_trace(go.Scatter(x=[scene.start[0]], y=[scene.start[1]], mode="markers", marker=dict(size=10, color=style.START, symbol="triangle-up", line=dict(color="black", width=1)), showlegend=False, hoverinfo="skip"), row=1, col=2)
    fig.add_trace(go.Scatter(x=[m.target[0]], y=[m.target[1]], mode="markers", marker=dict(size=14, color=style.TARGET, symbol="star", line=dict(color="black", width=1)), showlegend=False, hoverinfo="skip"), row=1, col=2)
    fig.add_trace(go.Scatter(x=_r(m.true[:, 0]), y=_r(m.true[:, 1]), mode="lines", line=dict(color="#bbbbbb", width=2), showlegend=False, hoverinfo="skip"), row=1, col=2)

    # Dynamic traces: updated by the slider's frames.
    states = step_states(scene, m)
    colour = style.solver_colour(m.solver)

    def dynamic(s: dict) -> list[dict]:
        """The moving traces as plain dicts: the frames skip plotly's (slow) validation."""
        p, e, u, g, path, fp = s["pose"], s["est"], s["uav"], s["tgt"], s["path"], s["foot"]
        return [
            dict(type="scatter3d", x=_r(path[:, 0]), y=_r(path[:, 1]), z=_r(path[:, 2]), mode="lines", line=dict(color=colour, width=6), name=f"path ({m.solver})"),
            dict(type="scatter3d", x=[float(p[0])], y=[float(p[1])], z=[float(p[2])], mode="markers", marker=dict(size=7, color="black"), name="vehicle (true)"),
            dict(type="scatter3d", x=[float(e[0])], y=[float(e[1])], z=[float(e[2])], mode="markers", marker=dict(size=6, color=style.EST_PATH, symbol="circle-open"), name="on-board estimate"),
            dict(type="scatter3d", x=_r(u[:, 0]), y=_r(u[:, 1]), z=_r(u[:, 2]), mode="markers", marker=dict(size=2, color=style.UAV_PARTICLES, opacity=0.7), name="UAV particles"),
            dict(type="scatter3d", x=_r(g[:, 0]), y=_r(g[:, 1]), z=_r(g[:, 2]), mode="markers", marker=dict(size=2, color=style.TARGET_PARTICLES, opacity=0.7), name="target particles"),
            dict(type="scatter3d", x=_r(fp[:, 0]), y=_r(fp[:, 1]), z=[0.01] * len(fp), mode="lines", line=dict(color=style.FOOTPRINT, width=5), name="camera footprint"),
            dict(type="scatter", x=_r(path[:, 0]), y=_r(path[:, 1]), mode="lines", line=dict(color=colour, width=3), showlegend=False),
            dict(type="scatter", x=[float(p[0])], y=[float(p[1])], mode="markers", marker=dict(size=12, color="black", symbol="triangle-up", angle=float(90 - np.degrees(p[3]))), showlegend=False),
            dict(type="scatter", x=[float(e[0])], y=[float(e[1])], mode="markers", marker=dict(size=10, color=style.EST_PATH, symbol="circle-open", line=dict(width=2)), showlegend=False),
            dict(type="scatter", x=_r(u[:, 0]), y=_r(u[:, 1]), mode="markers", marker=dict(size=4, color=style.UAV_PARTICLES, opacity=0.6), showlegend=False, hoverinfo="skip"),
            dict(type="scatter", x=_r(g[:, 0]), y=_r(g[:, 1]), mode="markers", marker=dict(size=4, color=style.TARGET_PARTICLES, opacity=0.6), showlegend=False, hoverinfo="skip"),
            dict(type="scatter", x=_r(fp[:, 0]), y=_r(fp[:, 1]), mode="lines", line=dict(color=style.FOOTPRINT, width=2.5), showlegend=False),
        ]

    first = len(fig.data)
    for i, tr in enumerate(dynamic(states[0])):
        kind = tr.pop("type")
        fig.add_trace(go.Scatter3d(tr) if kind == "scatter3d" else go.Scatter(tr), row=1, col=1 if i < 6 else 2)
    idx = list(range(first, len(fig.data)))
    slider = dict(
        active=0,
        currentvalue=dict(prefix="step ", font=dict(size=13), xanchor="right"),
        pad=dict(t=30, b=10, l=170),
        steps=[dict(label=s["label"], method="animate", args=[[str(k)], dict(mode="immediate", frame=dict(duration=0, redraw=True), transition=dict(duration=0))]) for k, s in enumerate(states)],
    )
    play = dict(
        type="buttons",
        direction="left",
        x=0.0,
        y=0.0,
        xanchor="left",
        yanchor="top",
        pad=dict(t=52, r=10),
        buttons=[
            dict(label="▶ play", method="animate", args=[None, dict(frame=dict(duration=600, redraw=True), transition=dict(duration=0), fromcurrent=True)]),
            dict(label="❚❚ pause", method="animate", args=[[None], dict(frame=dict(duration=0, redraw=False), mode="immediate")]),
        ],
    )
    fig.update_layout(
        title=dict(text=states[0]["text"], font=dict(size=13), x=0.01, xanchor="left", y=0.99, yref="container", yanchor="top"),
        sliders=[slider],
        updatemenus=[play],
        height=760,
        margin=dict(l=10, r=10, t=120, b=10),
        legend=dict(orientation="h", yanchor="bottom", y=1.01, x=0.0, font=dict(size=11)),
        scene=dict(
            xaxis=dict(title="x (m)", range=[lo[0], hi[0]]),
            yaxis=dict(title="y (m)", range=[lo[1], hi[1]]),
            zaxis=dict(title="z (m)", range=[lo[2], hi[2]]),
            aspectmode="manual",
            aspectratio=dict(x=(hi[0] - lo[0]) / 6, y=(hi[1] - lo[1]) / 6, z=(hi[2] - lo[2]) / 6),
            camera=dict(eye=dict(x=1.5, y=-1.5, z=1.1)),
        ),
        xaxis=dict(title="x (m)", range=[lo[0] - 0.2, hi[0] + 0.2], constrain="domain"),
        yaxis=dict(title="y (m)", range=[lo[1] - 0.2, hi[1] + 0.2], scaleanchor="x", scaleratio=1, constrain="domain"),
        plot_bgcolor="white",
    )
    out = fig.to_dict()
    out["frames"] = [dict(data=dynamic(s), traces=idx, name=str(k), layout=dict(title=dict(text=s["text"]))) for k, s in enumerate(states)]
    return out


def data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".gif": "image/gif", ".mp4": "video/mp4"}[path.suffix]
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


CSS = """
body { font-family: -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; margin: 0 auto; max-width: 1500px; padding: 0 18px 40px; color: #222; }
h1 { font-size: 22px; margin: 18px 0 4px; } h2 { font-size: 17px; margin: 26px 0 8px; border-bottom: 1px solid #ddd; padding-bottom: 3px; }
p.sub { color: #555; margin: 0 0 10px; }
table { border-collapse: collapse; font-size: 13px; margin: 6px 0 12px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
table.results td:nth-child(n+4) { text-align: right; }
figure { margin: 10px 0 18px; } figure img, figure video { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 13px; color: #444; margin-top: 4px; }
.mission { border: 1px solid #e5e5e5; }
select { font-size: 14px; padding: 2px 4px; }
"""

SELECT_JS = """
function ubnavShow(id) {
  document.querySelectorAll('.mission').forEach(function (d) { d.style.display = 'none'; });
  var el = document.getElementById(id); el.style.display = 'block';
  var plot = el.querySelector('.plotly-graph-div'); if (plot && window.Plotly) { Plotly.Plots.resize(plot); }
}
// A link can open a mission and a step: report.html#mission=1&step=5 (step=end: the last).
window.addEventListener('load', function () {
  var q = new URLSearchParams(location.hash.slice(1));
  var i = q.get('mission') || '0';
  if (q.has('mission')) {
    var sel = document.querySelector('select'); if (sel) { sel.value = 'scene' + i; } ubnavShow('scene' + i);
  }
  if (q.has('step')) {
    var plot = document.getElementById('plot' + i);
    if (!plot || !plot._transitionData) { return; }
    var names = (plot._transitionData._frames || []).map(function (f) { return f.name; });
    var step = q.get('step') === 'end' ? names[names.length - 1] : q.get('step');
    var k = names.indexOf(step);
    if (k >= 0) {
      Plotly.animate(plot, [step], {mode: 'immediate', frame: {duration: 0, redraw: true}, transition: {duration: 0}});
      Plotly.relayout(plot, {'sliders[0].active': k});
    }
  }
});
"""


def page(title: str, subtitle: str, scenes: Sequence[tuple[str, dict]], tables: Sequence[tuple[str, str]], figures: Sequence[tuple[str, Path]], files: Sequence[str]) -> str:
    """The whole page as one string: plotly.js inline, one interactive scene per mission (a
    selector switches between several), the tables, the static figures and the animation."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{CSS}</style>",
        f'<script type="text/javascript">{get_plotlyjs()}</script>',
        f"<script>{SELECT_JS}</script>",
        "</head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="sub">{html.escape(subtitle)}</p>',
        "<h2>Interactive scene</h2>",
        '<p class="sub">Drag to turn the 3D view; the slider steps through the actions: the vehicle where the action started, '
        "its on-board estimate, the belief's UAV (blue) and target (red) particles and the downward camera's footprint (green).</p>",
    ]
    if len(scenes) > 1:
        options = "".join(f'<option value="scene{i}">{html.escape(label)}</option>' for i, (label, _) in enumerate(scenes))
        parts.append(f'<p><label>mission: <select onchange="ubnavShow(this.value)">{options}</select></label></p>')
    for i, (label, fig) in enumerate(scenes):
        div = pio.to_html(fig, validate=False, full_html=False, include_plotlyjs=False, div_id=f"plot{i}", auto_play=False, config={"displaylogo": False, "responsive": True})
        parts.append(f'<div class="mission" id="scene{i}" style="display:{"block" if i == 0 else "none"}">{div}</div>')
    for heading, table in tables:
        parts.append(f"<h2>{html.escape(heading)}</h2>{table}")
    parts.append("<h2>Figures</h2>")
    for caption, path in figures:
        if path.suffix == ".mp4":
            media = f'<video controls loop src="{data_uri(path)}"></video>'
        else:
            media = f'<img alt="{html.escape(caption)}" src="{data_uri(path)}">'
        parts.append(f"<figure>{media}<figcaption>{html.escape(caption)} <code>{html.escape(path.name)}</code></figcaption></figure>")
    parts.append("<h2>Files</h2><ul>" + "".join(f"<li><code>{html.escape(f)}</code></li>" for f in files) + "</ul>")
    parts.append("</body></html>")
    return "\n".join(parts)

