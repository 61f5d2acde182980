"""Missions on the real autopilots: ArduCopter and PX4 (SIH) SITL binaries (tests/sitl.py finds
them; the tests skip with the reason when they are absent). Each autopilot runs in its own network
namespace and boots once for several missions flown back to back (ArduCopter needs 30-40 s before
it can arm). tests/sitl_camera.py stands in for the cameras on the autopilot's second link and
records the vehicle's own poses; every mission is checked against that record (tests/sitl.py's
``step_checks``), and every fault ends in its documented outcome with a complete mission.json."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

import ubnav
from sitl import ARDUCOPTER_PARAMETERS, Autopilot, Observer, missing, mission_scenario, origin_for, step_checks, ubnav_command

START = (3.0, 0.55, 0.7)
TARGETS = {"paper-five-obstacles": (5.0, 1.0, 0.15), "paper-four-obstacles-tags": (2.65, -2.33, 0.15)}
MISSION_TIMEOUT = 240.0


class Vehicle:
    """One booted SITL and the missions flown on it, one after the other."""

    def __init__(self, kind: str, instance: int, workdir: Path) -> None:
        self.autopilot = Autopilot(kind, instance, workdir / "autopilot", (ARDUCOPTER_PARAMETERS,) if kind == "arducopter" else ())
        self.workdir = workdir
        self.origin = (START[0], START[1], 0.0)
        self.poses: list[dict] = []
        self.count = 0

    def start(self, base: str, target, extra: str = "", *args: str) -> tuple[subprocess.Popen, Observer, Path, dict]:
        """Starts a mission of ``base`` from where the vehicle stands, with the cameras and the
        observer on the second link; returns the ubnav process, the observer, the mission
        directory and the scenario (JSON)."""
        self.count += 1
        run = self.workdir / f"mission{self.count}"
        run.mkdir()
        self.origin = origin_for(START, self.poses, self.origin)
        scenario_path = mission_scenario(run / "scenario.toml", base, self.origin, extra)
        log = open(run / "ubnav.log", "w")
        process = self.autopilot.inside(ubnav_command("run", str(scenario_path), "--vehicle", self.autopilot.connection, f"--target={','.join(map(str, target))}", "--out", str(run), "--no-report", *args), stdout=log, stderr=subprocess.STDOUT)
        observer = Observer(self.autopilot, scenario_path, target, self.origin, run / "poses.jsonl")
        return process, observer, run, json.loads(ubnav.load_scenario(scenario_path).to_json())

    def finish(self, process: subprocess.Popen, observer: Observer, run: Path) -> tuple[int, dict | None]:
        """Waits for the mission's end and the vehicle on the ground, disarmed."""
        try:
            code = process.wait(timeout=MISSION_TIMEOUT)
        except subprocess.TimeoutExpired:
            process.kill()
            code = process.wait()
        observer.wait_for(lambda p: not p["armed"], 60.0)
        self.poses = observer.poses() or self.poses
        observer.stop()
        path = run / "mission.json"
        return code, json.loads(path.read_text()) if path.exists() else None

    def fly(self, base: str, target, extra: str = "", *args: str):
        process, observer, run, scenario = self.start(base, target, extra, *args)
        code, record = self.finish(process, observer, run)
        assert record is not None, (run / "ubnav.log").read_text()[-3000:]
        return code, record, scenario, self.poses, run

    def close(self) -> None:
        self.autopilot.stop()


def boot(kind: str, instance: int, tmp_path_factory):
    reason = missing(kind)
    if reason:
        pytest.skip(reason)
    vehicle = Vehicle(kind, instance, tmp_path_factory.mktemp(kind))
    yield vehicle
    vehicle.close()


@pytest.fixture(scope="module")
def arducopter(tmp_path_factory):
    yield from boot("arducopter", 3, tmp_path_factory)


@pytest.fixture(scope="module")
def px4(tmp_path_factory):
    yield from boot("px4", 0, tmp_path_factory)


def assert_flown(code: int, record: dict, scenario: dict, poses: list[dict], run: Path) -> None:
    log = (run / "ubnav.log").read_text()
    assert code == 0 and record["outcome"] == "detected", f"exit {code}, {record['outcome']}: {record['events']}\n{log[-2000:]}"
    assert (run / "mission.mcap").stat().st_size > 0
    problems = step_checks(record, scenario, poses)
    assert not problems, "\n".join(problems)


MISSIONS = [(base, solver) for base in TARGETS for solver in ("pomcp", "abt")]


@pytest.mark.parametrize(("base", "solver"), MISSIONS)
def test_arducopter_flies_the_paper_scenarios_to_detection(arducopter: Vehicle, base: str, solver: str):
    assert_flown(*arducopter.fly(base, TARGETS[base], "", "--solver", solver))


@pytest.mark.parametrize(("base", "solver"), MISSIONS)
def test_px4_flies_the_paper_scenarios_to_detection(px4: Vehicle, base: str, solver: str):
    assert_flown(*px4.fly(base, TARGETS[base], "", "--solver", solver))


def test_px4_flies_the_rates_path_to_detection(px4: Vehicle):
    assert_flown(*px4.fly("paper-five-obstacles", TARGETS["paper-five-obstacles"], '\ncommand = "rates"\n'))


def interrupt_when(vehicle: Vehicle, condition, base="paper-five-obstacles"):
    """A mission Ctrl-C'd once the observer shows ``condition``; its exit code and record."""
    process, observer, run, _ = vehicle.start(base, (1.0, 6.5, 0.15))
    assert observer.wait_for(condition, 120.0), (run / "ubnav.log").read_text()[-2000:]
    process.send_signal(signal.SIGINT)
    return vehicle.finish(process, observer, run)


@pytest.mark.parametrize("fixture", ["arducopter", "px4"])
def test_ctrl_c_during_the_take_off_lands_and_keeps_the_record(fixture: str, request):
    vehicle = request.getfixturevalue(fixture)
    code, record = interrupt_when(vehicle, lambda p: p["armed"] and p["position"][2] > 0.2)
    assert code == 130 and record["outcome"] == "aborted", record and record["events"]
    assert record["steps"] == 0
    assert not vehicle.poses[-1]["armed"], "landed and disarmed"


@pytest.mark.parametrize("fixture", ["arducopter", "px4"])
def test_ctrl_c_during_the_mission_lands_and_keeps_the_record(fixture: str, request):
    vehicle = request.getfixturevalue(fixture)
    flying = {"since": None}

    def flying_a_while(p):
        if p["armed"] and abs(p["position"][2] - START[2]) < 0.1:
            flying["since"] = flying["since"] or time.monotonic()
        return flying["since"] is not None and time.monotonic() - flying["since"] > 9.0

    code, record = interrupt_when(vehicle, flying_a_while)
    assert code == 130 and record["outcome"] == "aborted", record and record["events"]
    assert record["steps"] >= 1 and [e["kind"] for e in record["events"]][-2:] == ["aborted", "land"]
    assert not vehicle.poses[-1]["armed"]
