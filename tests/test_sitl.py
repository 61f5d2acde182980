"""Missions on the real autopilots: ArduCopter and PX4 (SIH) SITL binaries (tests/sitl.py finds
them; the tests skip with the reason when they are absent). Each autopilot runs in its own network
namespace and boots once for several missions flown back to back (ArduCopter needs 30-40 s before
it can arm). tests/sitl_camera.py stands in for the cameras on the autopilot's second link and
records the vehicle's own poses; every mission is checked against that record (tests/sitl.py's
``step_checks``), and every fault ends in its documented outcome with a complete mission.json."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import ubnav
from sitl import ARDUCOPTER_GPS_DENIED, ARDUCOPTER_GPS_DENIED_PARAMETERS, ARDUCOPTER_GPS_DENIED_STEP_RESPONSE, ARDUCOPTER_PARAMETERS, CONTROL, IDENTIFY_REPEATS, PILOT_HOLD, PILOT_HOLD_MODE, PX4_PARAMETERS, RATES_CONTROL, STEP_RESPONSES, Autopilot, Observer, anchored_origin, attitude_estimate_error, extra_parameters, missing, mission_scenario, origin_for, pilot_command, step_checks, ubnav_command, velocity_estimate_error

START = (3.0, 0.55, 0.7)
TARGETS = {"paper-five-obstacles": (5.0, 1.0, 0.15), "paper-four-obstacles-tags": (2.65, -2.33, 0.15)}
MISSION_TIMEOUT = 240.0
MAV_CMD_DO_SET_MODE, MAV_CMD_NAV_LAND = 176, 21


class Vehicle:
    """One booted SITL and the missions flown on it, one after the other."""

    def __init__(self, kind: str, instance: int, workdir: Path, defaults: tuple[Path, ...] | None = None, extra: str = "", tables: Path | None = None) -> None:
        """``extra`` goes into every scenario's [mavlink]; ``tables`` are the step responses
        identified on this vehicle (this SITL's by default)."""
        if defaults is None:
            defaults = (ARDUCOPTER_PARAMETERS,) if kind == "arducopter" else (PX4_PARAMETERS,)
        self.autopilot = Autopilot(kind, instance, workdir / "autopilot", defaults + extra_parameters(kind))
        self.extra = extra
        self.tables = tables if tables is not None else STEP_RESPONSES.get(kind)
        self.workdir = workdir
        self.origin = (START[0], START[1], 0.0)
        self.poses: list[dict] = []
        self.count = 0
        self.current: subprocess.Popen | None = None
        self.observer: Observer | None = None

    def start(self, base: str, target, extra: str = "", *args: str, control: str | None = None, anchored: bool = False) -> tuple[subprocess.Popen, Observer, Path, dict]:
        """Starts a mission of ``base`` from where the vehicle stands, with the cameras and the
        observer on the second link, its altitude loop ``control`` (this SITL's by default) and
        the step-response tables identified on this SITL; ``anchored`` leaves `mavlink.origin`
        out, for the driver to anchor the frame itself. Returns the ubnav process, the
        observer, the mission directory and the scenario (JSON)."""
        kind = self.autopilot.kind
        tables = self.tables.read_text() if self.tables is not None else ""
        return self.launch(base, target, extra, (CONTROL[kind] if control is None else control) + tables, lambda run, scenario: ("run", scenario, "--vehicle", self.autopilot.connection, f"--target={','.join(map(str, target))}", "--out", str(run), "--no-report", *args), anchored)

    def start_identify(self, base: str) -> tuple[subprocess.Popen, Observer, Path, dict]:
        """Starts ``ubnav identify --vehicle`` on ``base`` from where the vehicle stands (its
        tables to ``tables.toml``, its logs to ``logs/``); the process, observer, directory and
        scenario."""
        return self.launch(base, (START[0], START[1] - 2.0, 0.15), "", CONTROL[self.autopilot.kind], lambda run, path: ("identify", path, "--vehicle", self.autopilot.connection, "--out", str(run / "tables.toml"), "--logs", str(run / "logs"), "--repeats", str(IDENTIFY_REPEATS[self.autopilot.kind])))

    def identify(self, base: str) -> tuple[int, Path, dict]:
        """An identification flown to its end ([`start_identify`]); its exit code, directory
        and scenario."""
        process, observer, run, scenario = self.start_identify(base)
        code, _ = self.finish(process, observer, run)
        return code, run, scenario

    def launch(self, base: str, target, extra: str, control: str, command, anchored: bool = False) -> tuple[subprocess.Popen, Observer, Path, dict]:
        self.end_leftover()
        self.count += 1
        run = self.workdir / f"mission{self.count}"
        run.mkdir()
        self.origin = origin_for(START, self.poses, self.origin)
        scenario_path = mission_scenario(run / "scenario.toml", base, None if anchored else self.origin, self.extra + extra, control)
        log = open(run / "ubnav.log", "w")
        self.current = process = self.autopilot.inside(ubnav_command(*command(run, str(scenario_path))), stdout=log, stderr=subprocess.STDOUT)
        self.observer = observer = Observer(self.autopilot, scenario_path, target, self.origin, run / "poses.jsonl")
        return process, observer, run, json.loads(ubnav.load_scenario(scenario_path).to_json())

    def end_leftover(self) -> None:
        """A mission a failed test left flying is interrupted (it lands) before the next starts."""
        if self.current is not None and self.current.poll() is None:
            self.current.send_signal(signal.SIGINT)
            try:
                self.current.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.current.kill()
                self.current.wait()
            time.sleep(10.0)
        if self.observer is not None and self.observer.process.poll() is None:
            self.observer.stop()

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

    def fly(self, base: str, target, extra: str = "", *args: str, control: str | None = None, anchored: bool = False):
        process, observer, run, scenario = self.start(base, target, extra, *args, control=control, anchored=anchored)
        code, record = self.finish(process, observer, run)
        assert record is not None, (run / "ubnav.log").read_text()[-3000:]
        return code, record, scenario, self.poses, run

    def close(self) -> None:
        self.end_leftover()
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


# A PX4 per test: after a landing, SIH's estimator may read the vehicle on the ground as already
# 0.7-0.8 m up (true height unchanged), so that the next take-off "reaches" the hover altitude on
# the ground and PX4's land detector disarms it at once (2 of 5 fault missions of one boot
# preempted within 2 s in one run of the suite, 1 of 5 in another); a fresh boot's first flight
# has not shown it.
@pytest.fixture
def px4(tmp_path_factory):
    yield from boot("px4", 1, tmp_path_factory)


def assert_flown(code: int, record: dict, scenario: dict, poses: list[dict], run: Path) -> None:
    log = (run / "ubnav.log").read_text()
    assert code == 0 and record["outcome"] == "detected", f"exit {code}, {record['outcome']}: {record['events']}\n{log[-2000:]}"
    assert (run / "mission.mcap").stat().st_size > 0
    problems = step_checks(record, scenario, poses)
    assert not problems, "\n".join(problems)


MISSIONS = [(base, solver) for base in TARGETS for solver in ("pomcp", "abt")]


# PX4 SIH: every manoeuvre flies, four rounds of them, but the mean of the 16 velocity steps
# reached 1.007 and 0.976 of the step (two boots), the altitude's 0.784: the east-axis steps
# scatter (sd 0.04-0.10) as PX4's east velocity estimate is 0.29 m/s (rms) off SIH's truth
# (docs/vehicles.md), so there are no PX4 tables to compare with.
@pytest.mark.parametrize("fixture", ["arducopter", pytest.param("px4", marks=pytest.mark.unverified)])
def test_identify_flies_the_step_responses_on_the_vehicle(fixture: str, request):
    vehicle = request.getfixturevalue(fixture)
    code, run, scenario = vehicle.identify("paper-five-obstacles")
    error, attitude = velocity_estimate_error(vehicle.poses), attitude_estimate_error(vehicle.poses)
    estimate = "" if error is None else f"\nthe autopilot's velocity estimate against the truth: {error[0]:.3f} m/s rms east, {error[1]:.3f} north"
    estimate += "" if attitude is None else f"\nits attitude estimate against the truth: roll {attitude[0]:.2f}°, pitch {attitude[1]:.2f}°, heading {attitude[2]:.2f}° rms"
    assert code == 0, (run / "ubnav.log").read_text()[-3000:] + estimate
    text = (run / "tables.toml").read_text()
    # Loaded as a scenario's: each table starts at 0 and settles within 2% of 1 by the action's end.
    identified = json.loads(ubnav.load_scenario(mission_scenario(run / "identified.toml", "paper-five-obstacles", vehicle.origin, "", text)).to_json())
    tables = identified["step_response"]
    for loop in ("velocity", "altitude"):
        assert all(b >= a - 0.05 for a, b in zip(tables[loop], tables[loop][1:])), f"{loop} rises: {tables[loop]}"
    # The committed tables are this SITL's: flown again, the response is the same within 0.05.
    committed = json.loads(ubnav.load_scenario(mission_scenario(run / "committed.toml", "paper-five-obstacles", vehicle.origin, "", vehicle.tables.read_text())).to_json())["step_response"]
    for loop in ("velocity", "altitude"):
        assert tables[loop] == pytest.approx(committed[loop], abs=0.05), (loop, tables[loop])
    sensors = identified["sensors"]
    assert 0.0 < sensors["velocity_sd"] < 0.2 and 0.0 < sensors["heading_sd_deg"] < 3.0 and 0.0 < sensors["altitude_sd"] < 0.1, sensors
    # Each step's log: the state moved at least half way to its reference within the action.
    logs = {p.stem: [[float(v) for v in line.split(",")] for line in p.read_text().splitlines()[1:]] for p in (run / "logs").glob("*.csv")}
    steps = ["forward", "backward", "left", "right", "climb", "descend"]
    rounds = IDENTIFY_REPEATS[vehicle.autopilot.kind]
    assert sorted(logs) == sorted(steps + [f"{name}-{r}" for r in range(2, rounds + 1) for name in steps]), "no action turns: no turn is flown"
    for name, rows in logs.items():
        changed = next(i for i, row in enumerate(rows) if row[1] != rows[0][1])
        start, reference = rows[changed - 1][2], rows[changed][1]
        end = next(row[2] for row in rows if row[0] >= rows[changed][0] + scenario["actions"]["duration"])
        assert (end - start) / (reference - start) > 0.5, f"{name}: from {start:.3f} to {end:.3f} of {reference:.3f}"
    assert not vehicle.poses[-1]["armed"], "landed and disarmed"


def test_ctrl_c_during_the_identification_lands_and_keeps_the_logs_flown(arducopter: Vehicle):
    # 25 s at the hover altitude: the 5 s hover and the first steps are flown, not all six.
    process, observer, run, _ = arducopter.start_identify("paper-five-obstacles")
    assert observer.wait_for(flying_for(25.0), 120.0), (run / "ubnav.log").read_text()[-2000:]
    process.send_signal(signal.SIGINT)
    code, _ = arducopter.finish(process, observer, run)
    log = (run / "ubnav.log").read_text()
    assert code == 130 and f"the logs of the steps flown are in {run / 'logs'}" in log, log[-2000:]
    assert not (run / "tables.toml").exists()
    flown = sorted(p.stem for p in (run / "logs").glob("*.csv"))
    assert "forward" in flown and len(flown) < 6, flown
    rows = (run / "logs" / "forward.csv").read_text().splitlines()
    assert rows[0] == "time,reference,measured" and len(rows) > 100, rows[:3]
    assert not arducopter.poses[-1]["armed"], "landed and disarmed"


@pytest.mark.parametrize(("base", "solver"), MISSIONS)
def test_arducopter_flies_the_paper_scenarios_to_detection(arducopter: Vehicle, base: str, solver: str):
    assert_flown(*arducopter.fly(base, TARGETS[base], "", "--solver", solver))


# After the missions above the vehicle stands metres from where ArduCopter's estimator started:
# without mavlink.origin the driver ties that place to uav.start and says so in the record, and
# the cameras (placed by the observer's truth) see the tags and the target where the plan does.
def test_without_an_origin_the_frame_is_anchored_where_the_vehicle_stands(arducopter: Vehicle):
    base = "paper-four-obstacles-tags"
    if math.dist(origin_for(START, arducopter.poses, arducopter.origin)[:2], START[:2]) < 0.5:
        # Run alone: a first mission takes the vehicle away from where its estimator started.
        assert_flown(*arducopter.fly(base, TARGETS[base], "", "--solver", "pomcp"))
    code, record, scenario, poses, run = arducopter.fly(base, TARGETS[base], "", "--solver", "pomcp", anchored=True)
    assert_flown(code, record, scenario, poses, run)
    # The observer's origin is the one that puts the vehicle's true place at the start.
    anchored = anchored_origin(record)
    assert math.dist(anchored, arducopter.origin[:2]) < 0.3, (anchored, arducopter.origin)
    assert math.dist(arducopter.origin[:2], START[:2]) > 0.5, "the local origin had moved away from the start, or the test shows nothing"


# Measured on the PX4 SIH SITL with tests/sitl_px4.parm and PX4_GNSS (three boots, the missions
# in this file's order; two more with other parameters): every mission detected its target and
# one passed every check, but in the others the true heading was 3.1-4.8 deg off the plan at
# some steps (PX4's estimate held it) and steps from rest or a reversal covered -0.02-0.19 m
# (docs/vehicles.md).
PX4_MODEL_MISMATCH = pytest.mark.xfail(reason="PX4 SIH: true heading 3-5° off its estimate, its velocity response lagging (steps from rest short of 0.2 m), step-response tables not identified on it", strict=False)
# Bounds a PX4 mission that does not find the target (the paper's 120 s would take the suite's time).
PX4_TIME_LIMIT = "\n[runtime]\ntime_limit = 45.0\n"
# PX4 SIH flies with GNSS: its local position (within 0.2-0.3 m of SIH's truth) holds the estimate,
# where its velocity estimate, ~0.1 m/s off for tens of seconds, would carry the dead reckoning off.
PX4_GNSS = "\n[sensors]\nposition_sd = 0.15\n"


@pytest.mark.unverified
@PX4_MODEL_MISMATCH
@pytest.mark.parametrize(("base", "solver"), MISSIONS)
def test_px4_flies_the_paper_scenarios_to_detection(px4: Vehicle, base: str, solver: str):
    assert_flown(*px4.fly(base, TARGETS[base], PX4_GNSS, "--solver", solver, control=CONTROL["px4"] + PX4_TIME_LIMIT))


@pytest.mark.unverified
@PX4_MODEL_MISMATCH
def test_px4_flies_the_rates_path_to_detection(px4: Vehicle):
    assert_flown(*px4.fly("paper-five-obstacles", TARGETS["paper-five-obstacles"], '\ncommand = "rates"\n' + PX4_GNSS, control=RATES_CONTROL + PX4_TIME_LIMIT))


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
    code, record = interrupt_when(vehicle, flying_for(9.0))
    assert code == 130 and record["outcome"] == "aborted", record and record["events"]
    kinds = [e["kind"] for e in record["events"]]
    assert record["steps"] >= 1 and "aborted" in kinds and kinds.index("land") == kinds.index("aborted") + 1, kinds
    assert not vehicle.poses[-1]["armed"]


def flying_for(seconds: float):
    """An observer condition: airborne at the hover altitude for ``seconds``."""
    since = {"t": None}

    def condition(p):
        if p["armed"] and abs(p["position"][2] - START[2]) < 0.1:
            since["t"] = since["t"] or time.monotonic()
        return since["t"] is not None and time.monotonic() - since["t"] > seconds

    return condition


@pytest.mark.parametrize("fixture", ["arducopter", "px4"])
def test_a_pilot_switching_the_mode_preempts_the_mission(fixture: str, request):
    vehicle = request.getfixturevalue(fixture)
    process, observer, run, _ = vehicle.start("paper-five-obstacles", (1.0, 6.5, 0.15))
    assert observer.wait_for(flying_for(8.0), 150.0), (run / "ubnav.log").read_text()[-2000:]
    assert pilot_command(vehicle.autopilot, MAV_CMD_DO_SET_MODE, PILOT_HOLD[fixture]) == 0
    taken = observer.poses()[-1]
    code = process.wait(timeout=30)
    record = json.loads((run / "mission.json").read_text())
    assert code == 0 and record["outcome"] == "preempted", record["events"]
    assert "land" not in [e["kind"] for e in record["events"]], "it never fights the pilot"
    time.sleep(2.0)
    held = observer.poses()[-1]
    # The hold is the autopilot's: PX4's holds its own height (barometer and GNSS, 0.1-0.7 m off
    # the true one the observer records; 0.72 m higher 3 s after the switch in one CI run), so
    # what is asserted is that nobody took the vehicle back from the pilot or brought it down.
    assert held["armed"] and held["mode"] == PILOT_HOLD_MODE[fixture], f"left armed in the pilot's mode: {taken} then {held}"
    assert held["position"][2] > taken["position"][2] - 0.3, f"not brought down: {taken} then {held}"
    # The pilot lands it.
    assert pilot_command(vehicle.autopilot, MAV_CMD_NAV_LAND, []) == 0
    vehicle.finish(process, observer, run)
    assert not vehicle.poses[-1]["armed"]


@pytest.mark.parametrize("fixture", ["arducopter", "px4"])
def test_a_paused_autopilot_holds_then_resumes(fixture: str, request):
    vehicle = request.getfixturevalue(fixture)
    # Paused during a long hover; the mission then goes on (bounded: PX4's may not detect).
    process, observer, run, _ = vehicle.start("paper-five-obstacles", TARGETS["paper-five-obstacles"], "\n[vehicle]\nhover_time = 12.0\n[runtime]\ntime_limit = 30.0\n")
    assert observer.wait_for(flying_for(3.0), 150.0), (run / "ubnav.log").read_text()[-2000:]
    vehicle.autopilot.signal(signal.SIGSTOP)
    time.sleep(3.0)
    vehicle.autopilot.signal(signal.SIGCONT)
    code, record = vehicle.finish(process, observer, run)
    kinds = [e["kind"] for e in record["events"]]
    assert "link_hold" in kinds and "link_restored" in kinds, record["events"]
    assert record["outcome"] in ("detected", "timeout") and record["steps"] >= 1, record["events"]
    assert kinds.index("link_restored") > kinds.index("link_hold") and "link_lost" not in kinds


@pytest.mark.parametrize("fixture", ["arducopter", "px4"])
def test_a_killed_autopilot_is_link_lost_with_the_record_complete(fixture: str, request):
    # The last test of each autopilot: it kills the one booted for them.
    vehicle = request.getfixturevalue(fixture)
    process, observer, run, _ = vehicle.start("paper-five-obstacles", (1.0, 6.5, 0.15))
    assert observer.wait_for(flying_for(8.0), 150.0), (run / "ubnav.log").read_text()[-2000:]
    vehicle.autopilot.signal(signal.SIGKILL)
    code = process.wait(timeout=60)
    observer.stop()
    record = json.loads((run / "mission.json").read_text())
    assert code == 0 and record["outcome"] == "link_lost", record["events"]
    # A plan may fail and hold (hover_fallback) in the moments before the silence is noticed.
    kinds = [e["kind"] for e in record["events"] if e["kind"] != "hover_fallback"]
    assert kinds[:2] == ["link_lost", "land"] or "link_hold" in kinds
    assert record["steps"] >= 1 and (run / "mission.mcap").stat().st_size > 0
    # Silent telemetry is stale after mavlink.telemetry_timeout (0.5 s): from the hold on, the
    # estimate must not fly on at the last speed (into the geofence, as it once did).
    # (ArduCopter's TCP link closes at once: link_lost without a hold.)
    held = [record["flight_start"] + e["time"] for e in record["events"] if e["kind"] == "link_hold"]
    assert held or fixture == "arducopter", record["events"]
    trajectory = record["trajectory"]
    after = [p[:2] for t, p in zip(trajectory["time"], trajectory["estimated_pose"]) if held and t >= held[0]]
    assert max((math.dist(after[0], p) for p in after), default=0.0) < 0.05, after


# Where ArduCopter's SITL puts its home (and where a GPS-denied estimator is told its origin is).
SITL_HOME = "\ngps_origin = [-35.363262, 149.165237, 584.0]\n"


@pytest.fixture(scope="module")
def arducopter_gps_denied(tmp_path_factory):
    reason = missing("arducopter")
    if reason:
        pytest.skip(reason)
    defaults = (ARDUCOPTER_GPS_DENIED, ARDUCOPTER_PARAMETERS, ARDUCOPTER_GPS_DENIED_PARAMETERS)
    vehicle = Vehicle("arducopter", 4, tmp_path_factory.mktemp("arducopter-gps-denied"), defaults, SITL_HOME, ARDUCOPTER_GPS_DENIED_STEP_RESPONSE)
    yield vehicle
    vehicle.close()


# Both scenarios with POMCP (ABT's are in the study): the vehicle boots once more, ~1.5 min added.
@pytest.mark.parametrize("base", TARGETS)
def test_arducopter_without_gps_flies_on_optical_flow_to_detection(arducopter_gps_denied: Vehicle, base: str):
    # No GPS: its EKF flies on the simulated optical flow and rangefinder, once told its origin.
    assert_flown(*arducopter_gps_denied.fly(base, TARGETS[base], "", "--solver", "pomcp"))


# The study's size: missions per solver and paper scenario (seeds 0 .. N - 1) on each SITL.
STUDY_RUNS = int(os.environ.get("UBNAV_STUDY_RUNS", "10"))
# A JSON-lines file each study row is appended to (docs/vehicles.md's table), beside the printout.
STUDY_OUT = os.environ.get("UBNAV_SITL_STUDY")


def simulated_summary(base: str, solver: str, runs: int, out: Path) -> dict:
    """`ubnav eval` of ``base`` on the built-in simulator: the same target, solver and seeds as
    the SITL's missions; its summary row."""
    target = ",".join(map(str, TARGETS[base]))
    command = [sys.executable, "-m", "ubnav", "eval", base, "--solvers", solver, "--targets", target, "--runs", str(runs), "--seed", "0", "--out", str(out), "--no-report"]
    subprocess.run(command, check=True, capture_output=True)
    return json.loads((out / "summary.json").read_text())[0]


def mean_sd(values: list[float]) -> str:
    if not values:
        return "—"
    mean = sum(values) / len(values)
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else 0.0
    return f"{mean:.1f} ± {sd:.1f}"


def study_line(row: dict) -> str:
    """A study row as a line of docs/vehicles.md's table."""
    simulated = f"{row['simulated_flight_time_mean']:.1f} ± {row['simulated_flight_time_sd']:.1f}" if row["simulated_detected"] else "—"
    return f"| {row['autopilot']} | {row['scenario']} | {row['solver']} | {row['detected']}/{row['runs']} | {mean_sd(row['flight_times'])} | {row['simulated_detected']}/{row['runs']} | {simulated} |"


def study(vehicle: Vehicle, label: str, base: str, solver: str, out: Path) -> list[float]:
    """STUDY_RUNS missions of ``base`` with ``solver`` on ``vehicle``, seeds 0 .. N - 1, and the
    same on the built-in simulator; prints (and appends to STUDY_OUT) the row and returns the
    SITL's flight times of the detected missions."""
    outcomes = [vehicle.fly(base, TARGETS[base], "", "--solver", solver, "--seed", str(seed))[1] for seed in range(STUDY_RUNS)]
    times = [r["flight_time"] for r in outcomes if r["outcome"] == "detected"]
    sim = simulated_summary(base, solver, STUDY_RUNS, out)
    row = {"autopilot": label, "scenario": base, "solver": solver, "runs": STUDY_RUNS, "detected": len(times), "outcomes": [r["outcome"] for r in outcomes], "flight_times": times, "simulated_detected": round(sim["success_rate"] * sim["runs"]), "simulated_flight_time_mean": sim["flight_time_mean"], "simulated_flight_time_sd": sim["flight_time_sd"]}
    print(json.dumps(row))
    print(study_line(row))
    if STUDY_OUT:
        with open(STUDY_OUT, "a") as f:
            f.write(json.dumps(row) + "\n")
    return times


@pytest.mark.study
@pytest.mark.parametrize("fixture", ["arducopter", "px4"])
@pytest.mark.parametrize(("base", "solver"), MISSIONS)
def test_study_ten_missions_per_solver_and_scenario(fixture: str, base: str, solver: str, request, tmp_path):
    """`UBNAV_SITL_STUDY=study.jsonl pytest -m study tests/test_sitl.py -k "study and not px4" -s`
    (docs/vehicles.md's table; with the SITLs found): 10 missions per solver and paper scenario on each SITL with GPS, flown with the
    tables identified on it, seeds 0-9, at least 9 detected; beside them `ubnav eval` of the same
    on the built-in simulator."""
    times = study(request.getfixturevalue(fixture), fixture, base, solver, tmp_path / "eval")
    assert len(times) >= math.ceil(0.9 * STUDY_RUNS)


@pytest.mark.study
@pytest.mark.parametrize(("base", "solver"), MISSIONS)
def test_study_without_gps(arducopter_gps_denied: Vehicle, base: str, solver: str, tmp_path):
    """The same missions on ArduCopter without GPS (optical flow and rangefinder)."""
    times = study(arducopter_gps_denied, "arducopter-gps-denied", base, solver, tmp_path / "eval")
    assert len(times) >= math.ceil(0.9 * STUDY_RUNS)
