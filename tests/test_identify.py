"""`ubnav identify`: the planner's step responses agree with the simulated vehicle."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

import ubnav
from ubnav.identify import identify


def test_default_tables_are_the_simulated_vehicles():
    scenario = ubnav.load_scenario("paper-five-obstacles")
    measured = identify(scenario)
    defaults = json.loads(scenario.to_json())["step_response"]
    for loop in ("velocity", "heading", "altitude"):
        assert measured[loop] == pytest.approx(defaults[loop], abs=6e-4), loop


def test_a_flight_log_replaces_one_table(tmp_path: Path):
    log = tmp_path / "yaw.csv"
    rows = ["time,reference,measured"]
    for i in range(300):
        t = i * 0.01
        after = max(0.0, t - 0.5)
        rows.append(f"{t},{30.0 if t >= 0.5 else 0.0},{30.0 * (1 - math.exp(-after / 0.15))}")
    log.write_text("\n".join(rows))
    out = subprocess.run([sys.executable, "-m", "ubnav", "identify", "paper-five-obstacles", "--log", str(log), "--loop", "heading", "--out", str(tmp_path / "t.toml")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "t.toml").read_text()
    heading = [float(v) for v in text.split("heading = [")[1].split("]")[0].split(",")]
    assert heading == pytest.approx([1 - math.exp(-k * 0.1 / 0.15) for k in range(11)], abs=2e-3)
    # The printed tables are a valid [step_response] section.
    scenario = ubnav.Scenario.builtin("paper-five-obstacles").to_toml().split("[step_response]")[0]
    rest = ubnav.Scenario.builtin("paper-five-obstacles").to_toml().split("[step_response]")[1].split("\n[", 1)[1]
    ubnav.Scenario.from_toml(scenario + text + "\n[" + rest)


def test_broken_logs_are_clear_errors(tmp_path: Path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,reference\n0,1\n")
    out = subprocess.run([sys.executable, "-m", "ubnav", "identify", "paper-five-obstacles", "--log", str(bad), "--loop", "velocity"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "missing column(s) measured" in out.stderr
    flat = tmp_path / "flat.csv"
    flat.write_text("time,reference,measured\n0,1,0\n1,1,0\n2,1,0\n")
    out = subprocess.run([sys.executable, "-m", "ubnav", "identify", "paper-five-obstacles", "--log", str(flat), "--loop", "velocity"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "never changes" in out.stderr and "Traceback" not in out.stderr
