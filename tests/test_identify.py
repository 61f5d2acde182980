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
    for loop in ("velocity", "velocity_reversal", "heading", "altitude"):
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


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_log_values_are_errors_naming_row_and_column(tmp_path: Path, value: str):
    # NaN and inf parse as floats; the table came out as nan with exit status 0.
    log = tmp_path / "log.csv"
    rows = ["time,reference,measured"] + [f"{i * 0.1},{1 if i >= 2 else 0},{value if i == 4 else 0.1 * i}" for i in range(30)]
    log.write_text("\n".join(rows))
    out = subprocess.run([sys.executable, "-m", "ubnav", "identify", "paper-five-obstacles", "--log", str(log), "--loop", "velocity"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout
    message = " ".join(out.stderr.split())
    assert f"{log}: row 5 (not counting the header): measured is" in message and "not a finite number" in message, message
    with pytest.raises(ValueError, match="row 2 .*: time is NaN"):
        ubnav._core.response_from_log([0.0, math.nan, 2.0], [0.0, 1.0, 1.0], [0.0, 0.5, 1.0], 0.1, 1.0)
