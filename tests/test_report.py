"""Reports (`ubnav report`, and at the end of run, eval and demo): figures from real short
missions are drawn and not blank, the animation is small, the HTML page is self-contained and
renders the scene in headless Chromium, and broken input gets a clear error."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import ubnav
from ubnav.missions import evaluate, run_mission, write_mission
from ubnav.outcomes import OUTCOMES
from ubnav.report import ReportError, make_report, style
from ubnav.report.data import load
from ubnav.report.tables import PAPER_TABLE3, comparison, paper_row

SIMS = 300
CORRIDOR = """
[scenario]
name = "tag-corridor"
description = "A tagged pillar beside the way to the target"

[region]
min = [0.0, 0.0, 0.0]
max = [6.0, 6.0, 2.2]

[[obstacles]]
name = "pillar"
min = [1.6, 2.5, 0.0]
max = [2.6, 3.1, 2.2]
tags = [{ id = 7, face = "-y", center = [2.4, 2.5, 0.8] }]

[[obstacles]]
name = "crate"
min = [3.8, 3.0, 0.0]
max = [5.0, 3.6, 0.8]

[uav]
start = [3.0, 0.55, 0.7]

[target]
locations = [[3.1, 4.4, 0.15]]

[sensors]
velocity_bias_sd = 0.06
"""


def ubnav_cli(*args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=timeout)


def rgb(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), dtype=int)


def pixels_near(img: np.ndarray, colour: str, tol: int = 40) -> int:
    """How many pixels lie within ``tol`` (per channel) of ``colour``."""
    c = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)])
    return int(np.all(np.abs(img - c) <= tol, axis=-1).sum())


def assert_not_blank(path: Path, min_colours: int = 12) -> np.ndarray:
    img = rgb(path)
    assert img.std() > 10, f"{path.name} is (nearly) one colour"
    q = img // 16
    colours = len(np.unique(q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]))
    assert colours >= min_colours, f"{path.name} has only {colours} colours"
    return img


@pytest.fixture(scope="module")
def mission_dir(tmp_path_factory) -> Path:
    """The demo's mission (five obstacles, target (5.0, 6.0, 0.15)), flown with a small budget."""
    out = tmp_path_factory.mktemp("mission")
    scenario = ubnav.load_scenario("paper-five-obstacles")
    write_mission(run_mission(scenario, (5.0, 6.0, 0.15), simulations=SIMS, seed=0), out)
    return out


@pytest.fixture(scope="module")
def mission_report(mission_dir):
    return make_report(mission_dir)


@pytest.fixture(scope="module")
def tag_mission(tmp_path_factory):
    """A mission from a user scenario file in which the front camera reads an AR tag."""
    out = tmp_path_factory.mktemp("tagged")
    scenario_file = out / "corridor.toml"
    scenario_file.write_text(CORRIDOR)
    scenario = ubnav.load_scenario(scenario_file)
    for seed in range(12):
        record = run_mission(scenario, scenario.target_locations[0], simulations=SIMS, seed=seed)
        if record["tag_fixes"] > 0 and record["outcome"] == "detected":
            write_mission(record, out / "mission")
            return out / "mission", scenario_file
    pytest.fail("no seed read the tag")


@pytest.fixture(scope="module")
def eval_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval")
    scenario = ubnav.load_scenario("paper-five-obstacles")
    evaluate(scenario, solvers=["pomcp"], targets=[(5.0, 1.0, 0.15), (5.0, 6.0, 0.15)], runs=2, out_dir=out, jobs=2, simulations=SIMS)
    return out


# ------------------------------------------------------------------- one mission


def test_mission_report_writes_every_part(mission_report, mission_dir):
    out = mission_dir / "report"
    assert mission_report.out_dir == out and mission_report.kind == "mission"
    names = {p.name for p in mission_report.files}
    assert names == {"trajectory.png", "belief.png", "estimate.png", "animation.gif", "summary.md", "table3.csv", "report.html"}
    assert all(p.exists() and p.stat().st_size > 0 for p in mission_report.files)
    assert mission_report.html == out / "report.html"


def test_trajectory_figure_shows_the_scene_and_path(mission_report, mission_dir):
    img = assert_not_blank(mission_dir / "report" / "trajectory.png")
    assert pixels_near(img, style.SOLVER_COLOURS["pomcp"], 30) > 200, "the POMCP path (red)"
    assert pixels_near(img, style.LOW, 25) > 2000, "the low obstacles (sand)"
    assert pixels_near(img, style.FOOTPRINT, 30) > 100, "the camera footprint at detection"
    assert pixels_near(img, style.START, 30) > 20 and pixels_near(img, style.TARGET, 30) > 20, "start and target"


def test_belief_figure_shows_both_particle_clouds(mission_report, mission_dir):
    m = load(mission_dir)
    steps = m.chosen_steps()
    assert steps[0][0] == 0 and steps[-1][0] == len(m.records) - 1 and len(steps) >= 3
    img = assert_not_blank(mission_dir / "report" / "belief.png")
    assert pixels_near(img, style.UAV_PARTICLES, 40) > 200
    assert pixels_near(img, style.TARGET_PARTICLES, 40) > 200


def test_estimate_figure_and_tag_fixes(tag_mission):
    mission, scenario_file = tag_mission
    report = make_report(mission, scenario=scenario_file, animation="none")
    assert {p.name for p in report.files} == {"trajectory.png", "belief.png", "estimate.png", "summary.md", "table3.csv", "report.html"}
    m = load(mission, scenario_file)
    # The tag in view from the true pose at 10 Hz matches the fixes applied at 100 Hz.
    assert len(m.tag_samples) > 0
    assert abs(10 * len(m.tag_samples) - m.record["tag_fixes"]) <= 20
    err = np.hypot(*(m.est[:, :2] - m.true[:, :2]).T)
    first = m.tag_samples[0]
    assert err[first] < 0.1 < err[first - 1], "the fix resets the drifted estimate"
    assert any(label == "AR tag read" for _, label in m.chosen_steps())
    img = assert_not_blank(report.out_dir / "estimate.png")
    assert pixels_near(img, style.TAG, 30) > 150, "tag sightings marked"
    assert pixels_near(img, style.EST_PATH, 30) > 100 and pixels_near(img, style.TRUE_PATH, 20) > 100


def test_animation_is_small_and_moves(mission_report, mission_dir):
    gif = Image.open(mission_dir / "report" / "animation.gif")
    assert 10 <= gif.n_frames <= 60
    assert (mission_dir / "report" / "animation.gif").stat().st_size < 2_000_000
    gif.seek(0)
    first = np.asarray(gif.convert("RGB"), dtype=int)
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"), dtype=int)
    assert first.std() > 10 and np.abs(first - last).sum() > 0


def test_tables_put_the_results_beside_table_3(mission_report, mission_dir):
    md = (mission_dir / "report" / "summary.md").read_text()
    assert "Table 3" in md and "detected" in md
    rows = list(map(str.split, (mission_dir / "report" / "table3.csv").read_text().splitlines()))
    assert len(rows) == 1 + 1 + 3, "header, this mission (beside Table 3's row), Table 3's other rows"
    csv = (mission_dir / "report" / "table3.csv").read_text()
    assert "POMCP,5,\"(5, 6, 0.15)\",1,100%" in csv and ",14,25,100%" in csv
    assert paper_row("abt", (2.65, -2.33, 0.15), 4)["success_real"] == 80
    assert paper_row("pomcp", (5.0, 6.0, 0.15), 4) is None, "the number of obstacles is part of the match"
    row = comparison([{"solver": "pomcp", "target": [2.65, -2.33, 0.15], "runs": 10, "success_rate": 0.9, "collision_rate": 0.1, "flight_time_mean": 18.0, "flight_time_sd": 2.0}], 4)
    assert row[0][3:] == ["10", "90%", "10%", "18.0 ± 2.0", "20", "21", "100%"]
    assert len(row) == len(PAPER_TABLE3)


def test_html_is_self_contained(mission_report, mission_dir):
    text = (mission_dir / "report" / "report.html").read_text()
    # plotly.js is inline (its bundle mentions map-tile servers, which a 3D scene never loads).
    bundle = re.search(r"<script type=\"text/javascript\">(.*?)</script>", text, re.S)
    assert bundle and len(bundle.group(1)) > 1_000_000 and "plotly.js" in bundle.group(1)[:2000]
    rest = text.replace(bundle.group(1), "")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", rest), "no external resources"
    assert "<script src" not in rest and "<link" not in rest
    assert "Plotly.newPlot" in rest
    assert rest.count("data:image/png;base64,") == 3 and "data:image/gif;base64," in rest
    m = load(mission_dir)
    frames = re.findall(r'"name":"(\d+)"', text.replace(" ", ""))
    assert len(set(frames)) >= len(m.records) + 1, "one slider step per action, and the end"


def chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def headless(args: list[str], page: Path, tmp: Path, fragment: str = "") -> subprocess.CompletedProcess:
    exe = chromium()
    if exe is None:
        pytest.skip("no chromium binary (chromium, chromium-browser, google-chrome) on PATH: cannot render the HTML page")
    cmd = [exe, "--headless", "--no-sandbox", "--hide-scrollbars", "--no-first-run", f"--user-data-dir={tmp / 'profile'}", "--virtual-time-budget=8000", *args, page.resolve().as_uri() + fragment]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def screenshot(page: Path, png: Path, tmp: Path, fragment: str = "") -> np.ndarray:
    out = headless(["--window-size=1400,1000", f"--screenshot={png}"], page, tmp, fragment)
    assert png.exists(), f"chromium wrote no screenshot: {out.stderr[-800:]}"
    return rgb(png)


def test_html_page_renders_the_scene_in_chromium(mission_report, mission_dir, tmp_path):
    img = screenshot(mission_dir / "report" / "report.html", tmp_path / "page.png", tmp_path, "#step=3")
    assert_not_blank(tmp_path / "page.png")
    h, w, _ = img.shape
    scene3d = img[150 : int(0.85 * h), : int(0.58 * w)]
    top = img[150 : int(0.85 * h), int(0.6 * w) :]
    # The WebGL 3D scene: shaded obstacle boxes (sand and slate hues), not an empty area.
    sandy = (scene3d[..., 0] > scene3d[..., 2] + 50) & (scene3d[..., 1] > scene3d[..., 2] + 20)
    assert sandy.sum() > 2000, "the 3D scene shows the low obstacles"
    assert pixels_near(scene3d, style.UAV_PARTICLES, 50) + pixels_near(scene3d, style.TARGET_PARTICLES, 50) > 20, "particles in 3D"
    assert pixels_near(top, style.FOOTPRINT, 40) > 50, "the footprint in the top view"


def test_html_step_slider_moves_the_scene(mission_report, mission_dir, tmp_path):
    """A link to a step (``#step=K``) drives the slider's frames, as dragging it does."""
    m = load(mission_dir)
    out = headless(["--dump-dom"], mission_dir / "report" / "report.html", tmp_path, "#step=end")
    assert out.returncode == 0, out.stderr[-800:]
    title = re.search(r'class="gtitle"[^>]*data-unformatted="([^"]*)"', out.stdout)
    assert title and title.group(1) == f"t = {m.record['flight_time']:.1f} s — end of the mission: detected"


def test_mp4_animation_where_ffmpeg_exists(mission_dir, tmp_path):
    if shutil.which("ffmpeg") is None:
        with pytest.raises(ReportError, match="needs ffmpeg"):
            make_report(mission_dir, out_dir=tmp_path, animation="mp4", html=False)
        return
    report = make_report(mission_dir, out_dir=tmp_path, animation="mp4", html=False)
    mp4 = tmp_path / "animation.mp4"
    assert mp4 in report.files and mp4.read_bytes()[4:8] == b"ftyp" and mp4.stat().st_size > 10_000


def test_runtime_events_and_held_steps(mission_report, mission_dir, tmp_path):
    """A planner fallback (no action, no planner statistics, an event) is drawn, not a crash."""
    record = json.loads((mission_dir / "mission.json").read_text())
    k = 2
    record["records"][k] |= {"action": None, "action_name": "hold (planner fallback)", "planner": None}
    record["events"] = [{"time": record["records"][k]["time"], "kind": "hover_fallback", "detail": "belief depleted"}]
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "mission.json").write_text(json.dumps(record))
    report = make_report(tmp_path / "m", animation="none")
    img = assert_not_blank(report.out_dir / "estimate.png")
    without = pixels_near(rgb(mission_dir / "report" / "estimate.png"), style.EVENT, 25)
    assert pixels_near(img, style.EVENT, 25) > without + 60, "the event's line"
    assert "hover_fallback at" in (report.out_dir / "summary.md").read_text()


# ------------------------------------------------------------------- evaluations


def test_evaluation_report(eval_dir, tmp_path):
    report = make_report(eval_dir, out_dir=tmp_path / "rep", animation="none")
    assert report.kind == "evaluation"
    names = {p.name for p in report.files}
    assert {"trajectories.png", "outcomes.png", "flight_times.png", "belief.png", "estimate.png", "report.html", "table3.csv"} <= names
    img = assert_not_blank(tmp_path / "rep" / "trajectories.png")
    assert pixels_near(img, style.SOLVER_COLOURS["pomcp"], 30) > 300
    img = assert_not_blank(tmp_path / "rep" / "outcomes.png")
    assert pixels_near(img, OUTCOMES[0].colour, 20) > 2000
    assert_not_blank(tmp_path / "rep" / "flight_times.png")
    text = (tmp_path / "rep" / "report.html").read_text()
    assert text.count('class="mission"') == 2 and "<select" in text, "one interactive scene per solver and target"
    csv = (tmp_path / "rep" / "table3.csv").read_text().splitlines()
    assert len(csv) == 1 + 2 + 3 and csv[2].startswith("POMCP,5,\"(5, 6, 0.15)\",2,")


# ------------------------------------------------------------------- errors and the command line


def test_bad_input_is_a_clear_error(tmp_path, mission_dir):
    with pytest.raises(ReportError, match="no such file"):
        make_report(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReportError, match="neither a mission .* nor an evaluation .*empty"):
        make_report(tmp_path / "empty")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "mission.json").write_text('{"scenario": "paper-five-obstacles", ')
    with pytest.raises(ReportError, match="not valid JSON"):
        make_report(broken)
    (broken / "mission.json").write_text('{"scenario": "paper-five-obstacles"}')
    with pytest.raises(ReportError, match="missing 'solver'"):
        make_report(broken)
    # A record without the scenario as flown (made before records kept it) is checked against
    # the name of the scenario given.
    old = json.loads((mission_dir / "mission.json").read_text())
    del old["scenario_toml"]
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "mission.json").write_text(json.dumps(old))
    with pytest.raises(ReportError, match="the scenario given is 'paper-four-obstacles-tags'"):
        make_report(tmp_path / "old", scenario="paper-four-obstacles-tags", out_dir=tmp_path / "x")
    # One that keeps it draws it and warns.
    report = make_report(mission_dir, scenario="paper-four-obstacles-tags", out_dir=tmp_path / "y", animation="none")
    assert len(report.warnings) == 1 and "differs from the one the mission flew" in report.warnings[0]


DAMAGE = [
    # Each is an error naming the field, not an IndexError, KeyError or TypeError traceback deep in a figure.
    ("records_empty", lambda r: r.update(records=[]), "records: has 0 steps but 'steps' is"),
    ("step_empty", lambda r: r["records"].__setitem__(0, {}), "records[0].index: missing"),
    ("no_belief", lambda r: r["records"][0].pop("belief"), "records[0].belief: missing"),
    ("flight_time_null", lambda r: r.update(flight_time=None), "flight_time: must be a finite number, got null"),
    ("target_text", lambda r: r.update(target="here"), 'target: must be 3 numbers, got "here"'),
    ("no_times", lambda r: r["trajectory"].update(time=[]), "trajectory.estimated_pose: has"),
    ("no_clock", lambda r: r.pop("clock"), "not a mission record: missing 'clock'"),
    ("time_nan", lambda r: r["records"][0].update(time=float("nan")), "records[0].time: must be a finite number, got NaN"),
    ("steps_negative", lambda r: r.update(steps=-1), "steps: must be a whole number ≥ 0, got -1"),
    ("outcome_unknown", lambda r: r.update(outcome="crashed"), 'outcome: must be one of detected, collision, out_of_region, timeout, link_lost, geofence, aborted, preempted, takeoff_failed, failed, got "crashed"'),
    ("planner_simulations_text", lambda r: r["records"][0]["planner"].update(simulations="many"), 'records[0].planner.simulations: must be a whole number ≥ 0, got "many"'),
    ("root_action_no_visits", lambda r: r["records"][0]["planner"]["root_actions"][0].pop("visits"), "records[0].planner.root_actions[0].visits: missing"),
    ("update_no_reused", lambda r: r["records"][1]["update"].pop("reused"), "records[1].update.reused: missing"),
    ("update_node_in_tree_number", lambda r: r["records"][1]["update"].update(node_in_tree=1), "records[1].update.node_in_tree: must be true or false, got 1"),
    ("observation_cell_short", lambda r: r["records"][1]["observation"].update(cell=[1, 2]), "records[1].observation.cell: must be a list of 3, got [1, 2]"),
]


@pytest.mark.parametrize("label, damage, message", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_a_damaged_record_is_named_by_report_and_export(tmp_path, mission_dir, label, damage, message):
    from ubnav.logs.mission_log import LogError
    from ubnav.logs.rosbag import export_rosbag2

    record = json.loads((mission_dir / "mission.json").read_text())
    damage(record)
    (tmp_path / "mission.json").write_text(json.dumps(record))
    with pytest.raises(ReportError, match=re.escape(message)):
        make_report(tmp_path, animation="none")
    with pytest.raises(LogError, match=re.escape(message)):
        export_rosbag2(tmp_path)


def test_a_mission_that_ended_before_its_first_action_is_reported(tmp_path, mission_dir):
    # An operator abort during the take-off hover: the hover flown, no action, no belief.
    record = json.loads((mission_dir / "mission.json").read_text())
    hover = [i for i, t in enumerate(record["trajectory"]["time"]) if t < record["flight_start"]]
    record["trajectory"] = {k: [v[i] for i in hover] for k, v in record["trajectory"].items()}
    detail = "operator abort (the abort flag was set); landing"
    record |= {"records": [], "steps": 0, "outcome": "aborted", "flight_time": 0.0, "discounted_return": 0.0, "events": [{"time": 0.0, "kind": "aborted", "detail": detail}, {"time": 0.0, "kind": "land", "detail": "aborted"}]}
    (tmp_path / "mission.json").write_text(json.dumps(record))
    out = ubnav_cli("report", str(tmp_path), "--animation", "none")
    assert out.returncode == 0, out.stderr
    report = tmp_path / "report"
    assert sorted(p.name for p in report.iterdir()) == ["report.html", "summary.md", "table3.csv", "trajectory.png"]
    summary = (report / "summary.md").read_text()
    assert "aborted before its first action" in summary and f"| reason | {detail} |" in summary and "| actions | none |" in summary
    page = (report / "report.html").read_text()
    assert "the mission ended before its first action: aborted" in page and detail in page
    # The scene is drawn without a path: above the legend, hardly a pixel of the solver's colour
    # (the hover's climb is a faint dotted line).
    img = assert_not_blank(report / "trajectory.png")
    assert pixels_near(img[: int(0.85 * img.shape[0])], style.SOLVER_COLOURS["pomcp"], 30) < 50


def test_report_command_errors(tmp_path, tag_mission):
    (tmp_path / "empty").mkdir()
    # A record of a custom scenario made before records kept the scenario as flown.
    old = json.loads((tag_mission[0] / "mission.json").read_text())
    del old["scenario_toml"]
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "mission.json").write_text(json.dumps(old))
    for args, words in (
        (["report", str(tmp_path / "empty")], "the directory is empty"),
        (["report", str(tmp_path / "nowhere")], "no such file or directory"),
        (["report", str(tmp_path / "old")], "pass the scenario file it flew with --scenario FILE"),
    ):
        out = ubnav_cli(*args)
        message = " ".join(out.stderr.split())
        assert out.returncode == 2 and words in message and "Traceback" not in out.stderr, out.stderr


def test_report_command_with_a_scenario_file(tmp_path, tag_mission):
    mission, scenario_file = tag_mission
    out = ubnav_cli("report", str(mission), "--scenario", str(scenario_file), "--out", str(tmp_path / "r"), "--animation", "none")
    assert out.returncode == 0, out.stderr
    assert "report.html" in out.stdout and (tmp_path / "r" / "report.html").exists()


def test_run_writes_a_report_unless_told_not_to(tmp_path):
    out = ubnav_cli("run", "paper-four-obstacles-tags", "--simulations", str(SIMS), "--out", str(tmp_path / "a"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "a" / "report" / "report.html").exists() and (tmp_path / "a" / "report" / "animation.gif").exists()
    assert "report:" in out.stdout
    out = ubnav_cli("run", "paper-four-obstacles-tags", "--simulations", str(SIMS), "--out", str(tmp_path / "b"), "--no-report")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "b" / "mission.json").exists() and not (tmp_path / "b" / "report").exists()


def test_run_from_a_scenario_file_reports_without_lookup(tmp_path):
    scenario_file = tmp_path / "corridor.toml"
    scenario_file.write_text(CORRIDOR)
    out = ubnav_cli("run", str(scenario_file), "--simulations", str(SIMS), "--out", str(tmp_path / "run"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "run" / "report" / "report.html").exists()
    record = json.loads((tmp_path / "run" / "mission.json").read_text())
    assert record["scenario"] == "tag-corridor"


def test_the_record_keeps_the_scenario_flown_and_report_warns_about_an_edited_file(tmp_path):
    """Edited after the flight, the file would have drawn the path through a new wall."""
    scenario_file = tmp_path / "corridor.toml"
    scenario_file.write_text(CORRIDOR)
    flown = ubnav_cli("run", str(scenario_file), "--simulations", str(SIMS), "--no-report", "--out", str(tmp_path / "m"))
    assert flown.returncode == 0, flown.stderr
    record = json.loads((tmp_path / "m" / "mission.json").read_text())
    assert ubnav.Scenario.from_toml(record["scenario_toml"]).to_toml() == ubnav.load_scenario(scenario_file).to_toml()
    # Without the file, the report draws the scenario as flown.
    plain = ubnav_cli("report", str(tmp_path / "m"), "--animation", "none")
    assert plain.returncode == 0 and "warning" not in plain.stderr, plain.stderr
    scenario_file.write_text(CORRIDOR.replace('max = [5.0, 3.6, 0.8]', 'max = [5.0, 3.6, 2.2]'))
    edited = ubnav_cli("report", str(tmp_path / "m"), "--scenario", str(scenario_file), "--animation", "none", "--out", str(tmp_path / "r"))
    assert edited.returncode == 0, edited.stderr
    warning = [line for line in edited.stderr.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and "differs from the one the mission flew" in warning[0], edited.stderr
    # It drew the one flown: the crate is as low as when it flew.
    assert load(tmp_path / "m", str(scenario_file)).scene.obstacles[1].max[2] == 0.8


def test_table_3_rows_only_for_the_papers_scenarios(tmp_path, tag_mission, mission_report, mission_dir):
    """A custom scenario's report listed the paper's four Table 3 rows as "not run here"."""
    report = make_report(tag_mission[0], out_dir=tmp_path / "r", animation="none")
    custom = (report.out_dir / "table3.csv").read_text()
    assert "not run here" not in custom and len(custom.strip().splitlines()) == 2
    paper = (mission_dir / "report" / "table3.csv").read_text()
    assert paper.count("not run here") == 3


def test_the_top_view_colours_the_path_by_altitude(mission_dir):
    from matplotlib.figure import Figure

    from ubnav.report import figures

    m = load(mission_dir)
    ax = Figure().add_subplot()
    line = figures._path_top(ax, m.scene, m, "#ff0000")
    colours = np.asarray(line.get_array())
    assert np.allclose(colours, 0.5 * (m.true[:-1, 2] + m.true[1:, 2]))
    assert colours.max() - colours.min() > 0.3, "the take-off climb is in the colours"
    assert line.norm.vmin == m.scene.region_min[2] and line.norm.vmax == m.scene.region_max[2]


def test_a_zoomed_view_shows_the_obstacles_it_cuts_whole(mission_dir):
    """The belief panels cropped obstacles at the window's edge."""
    from ubnav.report import figures

    scene = load(mission_dir).scene
    o = scene.obstacles[0]
    # A window around a point just inside the obstacle's corner.
    corner = np.array([[o.min[0] + 0.05, o.min[1] + 0.05]])
    (x0, x1), (y0, y1) = figures._window(scene, corner, pad=0.1, min_size=0.2)
    rlo, rhi = scene.region_min, scene.region_max
    assert x0 <= max(o.min[0], rlo[0] - 0.2) and x1 >= min(o.max[0], rhi[0] + 0.2)
    assert y0 <= max(o.min[1], rlo[1] - 0.2) and y1 >= min(o.max[1], rhi[1] + 0.2)


def test_a_mission_that_failed_on_an_error_gives_the_error_as_its_reason():
    from ubnav.report.tables import end_reason

    events = [{"time": 2.5, "kind": "failed", "detail": "vehicle driver failed: the flow sensor stopped answering"}, {"time": 2.5, "kind": "land", "detail": "failed"}]
    assert end_reason({"outcome": "failed", "events": events}) == "vehicle driver failed: the flow sensor stopped answering"
