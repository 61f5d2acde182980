"""`ubnav run` in simulation never loses its record: Ctrl-C ends the mission as `aborted` with a
complete mission.json and flight log that `ubnav report` reads; and in real time at the shipped
planning time the planner answers before each action ends."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from ubnav._core import builtin_scenarios
from ubnav.cli import main


def scenario(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(dict(builtin_scenarios())["paper-five-obstacles"] + extra)
    return path


def test_ctrl_c_on_a_simulated_run_keeps_a_reportable_record(tmp_path: Path):
    out = tmp_path / "run"
    # Real time, so that the mission is still flying when the signal comes; SIGINT's default
    # restored, as a background job of a script ignores it otherwise.
    command = ["env", "--default-signal=INT", sys.executable, "-m", "ubnav", "run", "paper-five-obstacles", "--realtime", "--planning-time", "0.2", "--target", "1,6.5,0.15", "--out", str(out), "--no-report"]
    run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "mission.mcap").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(7.0)  # the 5 s hover and a couple of actions
    run.send_signal(signal.SIGINT)
    stdout, stderr = run.communicate(timeout=60)
    assert run.returncode == 130, stderr
    assert "the mission record is kept" in stderr
    record = json.loads((out / "mission.json").read_text())
    assert record["outcome"] == "aborted" and record["steps"] >= 1
    assert [e["kind"] for e in record["events"]][-2:] == ["aborted", "land"]
    assert 6.0 < record["flight_start"] + record["flight_time"] < 30.0
    assert (out / "mission.mcap").stat().st_size > 0
    assert main(["report", str(out)]) == 0


def test_in_real_time_the_shipped_planning_time_answers_before_each_action_ends(tmp_path: Path):
    # planner.planning_time = actions.duration = 1 s, as shipped; a few actions after a short hover.
    path = scenario(tmp_path, "\n[vehicle]\nhover_time = 1.5\n[runtime]\ntime_limit = 5.0\n")
    out = tmp_path / "run"
    assert main(["run", str(path), "--realtime", "--target", "1,6.5,0.15", "--out", str(out), "--no-report"]) == 0
    record = json.loads((out / "mission.json").read_text())
    late = [e for e in record["events"] if e["kind"] == "planner_late"]
    assert record["steps"] >= 4
    # It was late on 8 of 9 steps when the search ran its full budget after the belief update.
    assert len(late) <= 1, late
    slack = record["timing"]["planner_slack_seconds"]
    assert len(slack) == record["steps"] + 1, "one answer per step and the first plan"
    assert sorted(slack)[len(slack) // 2] > 0.0
