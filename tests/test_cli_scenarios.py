"""`ubnav scenario ...` on good and broken files, as a user runs it."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

PAPER = ["paper-five-obstacles", "paper-four-obstacles-tags"]

GOOD = """
[scenario]
name = "mine"
[region]
min = [0.0, 0.0, 0.0]
max = [6.0, 6.0, 2.0]
[[obstacles]]
name = "box"
min = [2.0, 2.0, 0.0]
max = [3.0, 3.0, 1.0]
[uav]
start = [1.0, 1.0, 0.7]
[target]
locations = [[5.0, 5.0, 0.15]]
"""


def ubnav(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=120)


def test_help_lists_subcommands():
    out = ubnav("--help")
    assert out.returncode == 0
    assert "scenario" in out.stdout and "demo" in out.stdout


@pytest.mark.parametrize("name", PAPER)
def test_shipped_files_check(name, scenarios_dir):
    out = ubnav("scenario", "check", str(scenarios_dir / f"{name}.toml"))
    assert out.returncode == 0, out.stderr
    assert f"valid scenario {name}" in " ".join(out.stdout.split())


def test_check_json_summary(scenarios_dir):
    out = ubnav("scenario", "check", "--json", str(scenarios_dir / "paper-five-obstacles.toml"))
    data = json.loads(out.stdout)
    assert data["valid"] and len(data["models"]) == 4
    first = data["models"][0]
    assert first["target_mean"] == [1.0, 3.0, 0.15]
    # Footprint at the 0.7 m start altitude: 0.7·0.96 by 0.7·0.56.
    assert first["footprint_at_start"] == pytest.approx([0.672, 0.392])
    assert first["reward_range"] == [-70.0, 300.0]


def test_builtin_names_and_show():
    out = ubnav("scenario", "list")
    assert out.stdout.split() == PAPER
    shown = ubnav("scenario", "show", "paper-four-obstacles-tags")
    assert shown.returncode == 0
    assert "alpha_s = 0.2256" in shown.stdout and 'face = "-y"' in shown.stdout


def test_user_file(tmp_path: Path):
    f = tmp_path / "mine.toml"
    f.write_text(GOOD)
    out = ubnav("scenario", "check", str(f))
    assert out.returncode == 0, out.stderr


BROKEN = [
    ("missing field", GOOD.replace("start = [1.0, 1.0, 0.7]", ""), "uav", "missing field `start`"),
    ("wrong type", GOOD.replace("[1.0, 1.0, 0.7]", '"home"'), "uav.start", "invalid type"),
    ("NaN", GOOD.replace("[uav]", "[uav]\ncollision_radius = nan"), "uav.collision_radius", "finite"),
    ("negative size", GOOD.replace("max = [3.0, 3.0, 1.0]", "max = [3.0, 3.0, -1.0]"), "obstacles[0].max", "negative or zero size along z"),
    ("obstacle outside", GOOD.replace("max = [3.0, 3.0, 1.0]", "max = [3.0, 3.0, 2.5]"), "obstacles[0]", "not inside the flying region"),
    ("start in obstacle", GOOD.replace("[1.0, 1.0, 0.7]", "[2.5, 2.5, 0.5]"), "uav.start", "inside obstacle `box`"),
    ("unknown key", GOOD.replace("[uav]", "[uav]\nspeed = 3.0"), "uav.speed", "unknown field `speed`"),
    ("syntax", GOOD.replace("[uav]", "[uav"), "(syntax)", "line"),
    # These passed check and failed (or never ended) only when run.
    ("target spread", GOOD.replace("locations = [[5.0, 5.0, 0.15]]", "locations = [[5.0, 5.0, 0.15]]\nsd = [1e9, 1e9, 0.0]"), "target.sd[x]", "at most the region's size along x"),
    ("start spread", GOOD.replace("[uav]", "[uav]\nstart_sd = [1e6, 1e6, 1e6]"), "uav.start_sd[x]", "at most the region's size"),
    ("safety margin", GOOD + "[planner]\nsafety_margin = 50.0\n", "planner.safety_margin", "into obstacle `box`"),
    ("start on the floor", GOOD.replace("[1.0, 1.0, 0.7]", "[0.0, 0.0, 0.0]"), "uav.start", "within the collision radius 0.3 m of the flying region's faces"),
    ("target at the ceiling", GOOD.replace("[[5.0, 5.0, 0.15]]", "[[5.0, 5.0, 2.0]]"), "target.locations[0]", "can never see it"),
    ("runtime rate", GOOD + "[runtime]\nrate = 1e9\n", "runtime.rate", "at most 1000 Hz"),
    ("heading", GOOD.replace("[uav]", "[uav]\nheading_deg = -1e300"), "uav.heading_deg", "between -360 and 360 degrees"),
    ("heading sd", GOOD.replace("[uav]", "[uav]\nheading_sd_deg = 1e6"), "uav.heading_sd_deg", "at most 180 degrees"),
    ("action speed", GOOD + '[[actions.list]]\nname = "warp"\nforward = 1e6\nlateral = 0.0\nclimb = 0.0\nheading_deg = 90.0\n', "actions.list[0].forward", "between -30 and 30 m/s"),
    ("blank obstacle name", GOOD.replace('name = "box"', 'name = ""'), "obstacles[0].name", "must not be empty or blank"),
]


@pytest.mark.parametrize("label,text,field,problem", BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_files_get_one_clear_line(tmp_path: Path, label, text, field, problem):
    f = tmp_path / "broken.toml"
    f.write_text(text)
    out = ubnav("scenario", "check", str(f))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and "panicked" not in out.stderr
    message = " ".join(out.stderr.split())
    assert f"{f}: {field}: " in message, message
    assert problem in message, message


def test_missing_file_is_a_clear_error(tmp_path: Path):
    out = ubnav("scenario", "check", str(tmp_path / "nope.toml"))
    assert out.returncode == 2
    assert "no such scenario file" in out.stderr and "Traceback" not in out.stderr


def test_an_error_is_one_line_with_stderr_piped(tmp_path: Path):
    """Piped, rich assumed 80 columns and hard-wrapped a long error into two lines."""
    long_name = tmp_path / ("a-scenario-file-with-a-long-name-" * 3 + ".toml")
    out = ubnav("scenario", "check", str(long_name))
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and len(lines[0]) > 80, out.stderr
    assert lines[0].startswith("error: ") and "no such scenario file" in lines[0]


def test_check_prints_one_table_listing_every_target(scenarios_dir):
    out = ubnav("scenario", "check", str(scenarios_dir / "paper-five-obstacles.toml"))
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("flying region") == 1
    assert out.stdout.count("target locations") == 1
    assert all(t in out.stdout for t in ("(1, 3, 0.15)", "(1, 6.5, 0.15)", "(5, 1, 0.15)", "(5, 6, 0.15)"))


def test_draw_shows_a_scenario_before_it_flies(tmp_path: Path):
    import numpy as np
    from PIL import Image

    f = tmp_path / "mine.toml"
    f.write_text(GOOD)
    out = ubnav("scenario", "draw", str(f), "--out", str(tmp_path / "mine.png"))
    assert out.returncode == 0, out.stderr
    image = np.asarray(Image.open(tmp_path / "mine.png").convert("RGB"), dtype=int)
    assert image.shape[0] > 300 and (image.std(axis=(0, 1)) > 10).all(), "not a blank picture"
    page = ubnav("scenario", "draw", str(f), "--out", str(tmp_path / "mine.html"))
    assert page.returncode == 0, page.stderr
    import html

    text = html.unescape((tmp_path / "mine.html").read_text())
    assert "data:image/png;base64," in text and 'name = "box"' in text
    bad = ubnav("scenario", "draw", str(f), "--out", str(tmp_path / "mine.gif"))
    assert bad.returncode == 2 and "a .png or an .html file" in bad.stderr


def test_version():
    import ubnav as package

    out = ubnav("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"ubnav {package.__version__}"


@pytest.mark.parametrize("command", [["run", "paper-five-obstacles"], ["eval", "paper-five-obstacles"], ["benchmark", "tiger"]])
@pytest.mark.parametrize("spelling", ["--solver", "--solvers"])
def test_solver_and_solvers_are_the_same_option(command, spelling):
    """`run --solver` but `eval --solvers`: each command takes both spellings."""
    out = ubnav(*command, spelling, "nosuch", "--simulations", "1", "--out" if command[0] != "benchmark" else "--runs", "/nonexistent/x" if command[0] != "benchmark" else "1")
    assert out.returncode == 2, out.stderr
    assert "nosuch" in out.stderr and "unrecognized arguments" not in out.stderr
