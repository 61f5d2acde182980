"""Flying over MAVLink: the driver against a fake PX4 (tests/fake_px4.py, pymavlink and ubnav's own
simulator), and the fake PX4 against independent clients (pymavlink, MAVSDK). Everything listens
and sends on 127.0.0.1, on free ports; missions are short (real time, 0.25 s plans, 1 s hover)."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

import ubnav
from ubnav import VehicleError
from ubnav._core import MissionAbort, builtin_scenarios
from ubnav.cli import main
from ubnav.identify import identify
from ubnav.missions import fly_mission, write_mission

from conftest import ROOT
from sitl import anchored_origin

FAKE = ROOT / "tests" / "fake_px4.py"
BESIDE = (5.0, 1.0, 0.15)  # the target beside the start of the five-obstacle scenario
FAR = (5.0, 6.0, 0.15)
QUICK = """
[vehicle]
hover_time = 1.0
[planner]
planning_time = 0.25
particles = 300
[runtime]
time_limit = 20.0
[failsafe]
link_hold_after = 1.5
link_land_after = 3.0
[mavlink]
command_timeout = 1.0
ready_timeout = 3.0
"""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scenario_file(tmp_path: Path, base: str = "paper-five-obstacles", extra: str = "") -> Path:
    path = tmp_path / "quick.toml"
    path.write_text(dict(builtin_scenarios())[base] + QUICK + extra)
    return path


class Fake:
    """A running fake PX4 and what it printed."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.strip())

    def wait_for(self, line: str, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if line in self.lines:
                return True
            time.sleep(0.05)
        return False


@contextmanager
def fake_px4(scenario: Path, target, port: int, *extra: str):
    cmd = [sys.executable, str(FAKE), str(scenario), "--target", ",".join(map(str, target)), "--to", str(port), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=os.environ | {"PYTHONUNBUFFERED": "1"})
    try:
        yield Fake(proc)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def kinds(record: dict) -> list[str]:
    return [e["kind"] for e in record["events"]]


def test_a_mission_flies_through_a_fake_arducopter_to_detection(tmp_path: Path):
    """ArduCopter: GUIDED without streaming first, NAV_TAKEOFF before any setpoint is flown,
    copter mode numbers in the heartbeat."""
    path = scenario_file(tmp_path)
    port = free_port()
    with fake_px4(path, BESIDE, port, "--autopilot", "ardupilot") as fake:
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", BESIDE, seed=1)
        assert fake.wait_for("landed", timeout=15.0), fake.lines
    assert record["outcome"] == "detected", record["events"]
    steps = [line for line in fake.lines if not line.startswith("pose")]
    assert steps[:5] == ["mode GUIDED", "armed", "takeoff", "mode LAND", "landed"], fake.lines
    end = record["records"][-1]["estimated_pose"]
    assert end[0] > 3.5 and 0.4 < end[2] < 2.2, end


@pytest.mark.parametrize("command", ["velocity", "rates"])
def test_a_mission_flies_through_the_fake_px4_to_detection(tmp_path: Path, command: str):
    path = scenario_file(tmp_path, extra=f'command = "{command}"\n')
    port = free_port()
    with fake_px4(path, BESIDE, port) as fake:
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", BESIDE, seed=1)
        assert fake.wait_for("mode AUTO.LAND"), fake.lines
    assert record["outcome"] == "detected", record["events"]
    assert record["clock"] == "realtime" and record["target"] is None
    assert record["trajectory"]["true_pose"] == [], "a real vehicle has no true pose"
    steps = [line for line in fake.lines if not line.startswith("pose")]
    assert steps[:3] == ["mode OFFBOARD", "armed", "mode AUTO.LAND"], fake.lines
    # The estimate flew from the start towards the target beside it (+x), in the air.
    end = record["records"][-1]["estimated_pose"]
    assert end[0] > 3.5 and 0.4 < end[2] < 2.2, end
    assert record["detected_target_position"] is not None
    if command == "velocity":
        # The report draws a real flight from its estimate (there is no true pose or target).
        from ubnav.missions import write_mission
        from ubnav.report import make_report

        report = make_report(write_mission(record, tmp_path / "run").parent, scenario=ubnav.load_scenario(path), animation="none")
        assert report.html.exists()


def test_position_fixes_hold_the_estimate_from_where_the_climb_began(tmp_path: Path):
    """With sensors.position_sd the local position is the estimate's, and without mavlink.origin
    the place the climb begins is uav.start, wherever the autopilot's local frame started (here
    the vehicle stands 2 m South and 1 m West of it)."""
    path = scenario_file(tmp_path, extra="[sensors]\nposition_sd = 0.05\n")
    port = free_port()
    with fake_px4(path, BESIDE, port, "--local-offset=-2.0,-1.0") as fake:
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", BESIDE, seed=1)
        assert fake.wait_for("mode AUTO.LAND"), fake.lines
    assert record["outcome"] == "detected", record["events"]
    first = record["trajectory"]["estimated_pose"][0]
    assert math.hypot(first[0] - 3.0, first[1] - 0.55) < 0.05, first
    # The record says where that put the local origin: 1 m East and 2 m North of uav.start.
    origin = anchored_origin(record)
    assert math.dist(origin, (4.0, 2.55)) < 0.05, origin


def test_ubnav_run_flies_the_vehicle_and_ctrl_c_lands_it(tmp_path: Path):
    path = scenario_file(tmp_path)
    port, out = free_port(), tmp_path / "run"
    with fake_px4(path, FAR, port) as fake:
        run = subprocess.Popen([sys.executable, "-m", "ubnav", "run", str(path), "--vehicle", f"udp:127.0.0.1:{port}", "--target", "5,6,0.15", "--out", str(out), "--no-report"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert fake.wait_for("armed")
        time.sleep(5.0)  # the take-off, its settling and the 1 s hover: Ctrl-C mid-mission
        run.send_signal(signal.SIGINT)
        stdout, stderr = run.communicate(timeout=30)
        assert fake.wait_for("mode AUTO.LAND"), fake.lines
    # Interrupted (exit 130), with the record and the flight log complete and reportable.
    assert run.returncode == 130, stderr
    assert "the mission record is kept" in stderr
    record = json.loads((out / "mission.json").read_text())
    assert record["outcome"] == "aborted"
    assert kinds(record) == ["origin_anchored", "aborted", "land"]
    assert "aborted" in stdout
    assert (out / "mission.mcap").stat().st_size > 0, "a real flight leaves a flight log too"
    assert main(["report", str(out)]) == 0


def test_the_live_view_follows_a_real_vehicle(tmp_path: Path):
    """`ubnav run --vehicle ... --live`: take-off waits for the viewer, which then sees every
    action and the estimate (a real vehicle has no true pose to show)."""
    from test_logs import free_port as free_tcp_port
    from test_logs import watch_live_view

    path = scenario_file(tmp_path)
    port, live, out = free_port(), free_tcp_port(), tmp_path / "run"
    with fake_px4(path, BESIDE, port) as fake:
        args = ["run", str(path), "--vehicle", f"udp:127.0.0.1:{port}", "--target", "5,1,0.15", "--live", "--live-port", str(live), "--out", str(out), "--no-report"]
        run = subprocess.Popen([sys.executable, "-m", "ubnav", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert not fake.wait_for("armed", timeout=3.0), "took off before a viewer connected"
            advertised, counts = watch_live_view(live)
            stdout, stderr = run.communicate(timeout=90)
        finally:
            run.kill()
    assert run.returncode == 0, stderr
    record = json.loads((out / "mission.json").read_text())
    assert record["outcome"] == "detected", record["events"]
    assert counts["/belief/uav"] == counts["/planner/action"] == record["steps"]
    assert counts["/uav/pose/estimated"] == len(record["trajectory"]["time"])
    assert "/uav/pose/true" in advertised and "/uav/pose/true" not in counts


def test_a_cut_link_holds_then_lands(tmp_path: Path):
    path = scenario_file(tmp_path)
    port = free_port()
    with fake_px4(path, FAR, port, "--cut-link-at", "3.0") as fake:
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", FAR, seed=2)
        # The fake PX4 stops hearing setpoints too: its offboard-loss failsafe holds.
        assert fake.wait_for("mode AUTO.LOITER"), fake.lines
    assert record["outcome"] == "link_lost"
    # The telemetry stops with the heartbeats: stale after mavlink.telemetry_timeout (0.5 s).
    assert kinds(record) == ["origin_anchored", "telemetry_stale", "link_hold", "link_lost", "land"]
    stale, hold, lost = (e["time"] for e in record["events"][1:4])
    assert 0.6 < hold - stale < 1.3, "stale from 0.5 s of silence, held from 1.5 s"
    assert 1.3 < lost - hold < 1.8, "held from 1.5 s of silence, landed after 3 s"
    assert all(s["action"] is None for s in record["records"] if s["time"] > hold + 1e-6)


def test_an_operator_abort_lands(tmp_path: Path):
    path = scenario_file(tmp_path)
    port = free_port()
    abort = MissionAbort()
    with fake_px4(path, FAR, port) as fake:
        timer = threading.Timer(1.0, lambda: fake.wait_for("armed") and (time.sleep(2.0), abort.abort()))
        timer.start()
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", FAR, seed=3, abort=abort)
        timer.join()
        assert fake.wait_for("landed", timeout=5.0), fake.lines
    assert record["outcome"] == "aborted" and kinds(record) == ["aborted", "land"]


def test_the_geofence_lands_on_the_estimate(tmp_path: Path):
    # A post with an AR tag 0.75 m ahead of the start, mis-surveyed by 6 m to the West: its first
    # fix, during the hover, puts the estimate beyond the region's −x wall and its 0.5 m margin.
    post = '[[obstacles]]\nname = "post"\nmin = [2.9, 1.3, 0.0]\nmax = [3.1, 1.4, 1.0]\ntags = [{ id = 9, face = "-y", center = [3.0, 1.3, 0.7] }]\n'
    path = scenario_file(tmp_path, extra=post)
    port = free_port()
    with fake_px4(path, FAR, port, "--tag-offset=-6.0,0.0") as fake:
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", FAR, seed=1)
        assert fake.wait_for("mode AUTO.LAND"), fake.lines
    assert record["outcome"] == "geofence", record["events"]
    assert kinds(record) == ["origin_anchored", "geofence", "land"]
    x = float(re.search(r"estimated position \((-?[\d.]+),", record["events"][1]["detail"]).group(1))
    assert abs(x + 3.0) < 0.15, "the tag's (3.0, 0.55) fix, 6 m West"


def test_denied_arming_and_a_silent_vehicle_are_clear_errors(tmp_path: Path):
    path = scenario_file(tmp_path)
    port = free_port()
    with fake_px4(path, BESIDE, port, "--deny-arm"):
        # Refused for mavlink.ready_timeout: a record, the take-off failed, the vehicle told to land.
        record = fly_mission(ubnav.load_scenario(path), f"udp:127.0.0.1:{port}", BESIDE)
    assert record["outcome"] == "takeoff_failed" and record["steps"] == 0
    assert kinds(record) == ["takeoff_failed", "land"]
    assert "denied arming for 3 s" in record["events"][0]["detail"] and "MAV_RESULT_DENIED" in record["events"][0]["detail"]
    # A record without a step or a trajectory is still reported: its outcome and why.
    write_mission(record, tmp_path / "refused")
    assert main(["report", str(tmp_path / "refused"), "--animation", "none"]) == 0
    summary = (tmp_path / "refused" / "report" / "summary.md").read_text()
    assert "takeoff_failed before its first action" in summary and "| reason | take-off failed: the autopilot denied arming" in summary
    silent = ubnav.load_scenario(scenario_file(tmp_path, extra="heartbeat_timeout = 0.5\n"))
    with pytest.raises(VehicleError, match=r"no heartbeat from an autopilot on `udp:127.0.0.1:\d+` within 0.5 s"):
        fly_mission(silent, f"udp:127.0.0.1:{free_port()}", BESIDE)


@pytest.mark.parametrize(
    ("connection", "problem"),
    [("udp:127.0.0.1", "needs HOST:PORT"), ("udp:127.0.0.1:70000", "port `70000`"), ("usb:/dev/tty", "unknown scheme `usb`"), ("serial:/dev/ttyACM0:fast", "baud rate `fast`")],
)
def test_bad_connection_strings_name_the_problem(connection: str, problem: str, capsys):
    with pytest.raises(VehicleError, match=problem):
        fly_mission(ubnav.load_scenario("paper-five-obstacles"), connection, BESIDE)
    assert main(["run", "paper-five-obstacles", "--vehicle", connection, "--no-report"]) == 2
    assert problem in capsys.readouterr().err


def test_the_fake_behaves_like_px4_for_offboard(tmp_path: Path):
    """An independent pymavlink client: OFFBOARD is refused until setpoints stream, and PX4's
    0.5 s offboard-loss failsafe switches to hold when they stop."""
    from pymavlink import mavutil

    path = scenario_file(tmp_path)
    port = free_port()
    with fake_px4(path, BESIDE, port) as fake:
        gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=254)
        assert gcs.wait_heartbeat(timeout=5) is not None
        assert gcs.messages["HEARTBEAT"].autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
        mav = gcs.mav

        def set_offboard() -> int:
            mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
            return gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=3).result

        def setpoint() -> None:
            mav.set_position_target_local_ned_send(0, 1, 1, mavutil.mavlink.MAV_FRAME_BODY_NED, 0b0000_1111_1100_0111 & ~(1 << 10), 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)

        assert set_offboard() == mavutil.mavlink.MAV_RESULT_DENIED
        for _ in range(20):
            setpoint()
            time.sleep(0.05)
        assert set_offboard() == mavutil.mavlink.MAV_RESULT_ACCEPTED
        assert fake.wait_for("mode OFFBOARD")
        # The setpoints stop: back to hold within PX4's timeout.
        assert fake.wait_for("mode AUTO.LOITER", timeout=2.0), fake.lines
        gcs.close()


def test_mavsdk_sees_the_fake_as_a_px4_autopilot(tmp_path: Path):
    from mavsdk import Autopilot, ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.telemetry import Telemetry

    path = scenario_file(tmp_path)
    port = free_port()
    with fake_px4(path, BESIDE, port) as fake:
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = mavsdk.first_autopilot(timeout_s=10.0)
        assert system is not None and system.is_connected()
        assert system.autopilot_type() == Autopilot.PX4
        telemetry = Telemetry(system)
        time.sleep(1.0)
        position = telemetry.position()
        assert abs(position.latitude_deg - 47.397742) < 1e-5 and abs(position.relative_altitude_m) < 0.05
        assert abs(telemetry.attitude_euler().yaw_deg) < 5.0, "heading 90° (+y, North) is yaw 0"
        assert telemetry.armed() is False
        Action(system).arm()
        assert fake.wait_for("armed")
        deadline = time.monotonic() + 3.0
        while not telemetry.armed() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert telemetry.armed() is True
        mavsdk.destroy()


PERFECT_SENSORS = "[sensors]\nvelocity_sd = 0.0\nvelocity_bias_sd = 0.0\nheading_sd_deg = 0.0\nheading_bias_sd_deg = 0.0\naltitude_sd = 0.0\n"


def identify_scenario(tmp_path: Path) -> Path:
    """The quick scenario for identifying the fake: the rates path, noiseless sensors."""
    # PX4's absolute thrust adds a climb-rate loop under the altitude loop: kp 3 keeps the climb
    # within the centimetre the fake's range sensor reads (kp 4 overshot to 1.07 of the step).
    path = scenario_file(tmp_path, extra='command = "rates"\n' + PERFECT_SENSORS + "[control.altitude]\nkp = 3.0\n")
    # A confirmation waits for the fake's next heartbeat, 1 s apart: QUICK's 1 s command time-out
    # raced it (the arming was refused as unconfirmed under load).
    path.write_text(path.read_text().replace("command_timeout = 1.0", "command_timeout = 3.0"))
    return path


def test_identify_over_mavlink_measures_the_vehicles_own_tables(tmp_path: Path):
    # The fake flies ubnav's own simulator on the rates path with noiseless sensors. Its pacing
    # (and so the loop's latency) depends on the machine's load, so what is checked is what holds
    # on any machine: the tables are the mean of the logged steps' responses, each step moved the
    # state the commanded way, and the tables are a valid scenario's (settled by the action's end).
    # Two rounds of the manoeuvres: each table is the mean over both rounds' steps.
    path = identify_scenario(tmp_path)
    port, out, logs = free_port(), tmp_path / "tables.toml", tmp_path / "logs"
    with fake_px4(path, FAR, port) as fake:
        code = main(["identify", str(path), "--vehicle", f"udp:127.0.0.1:{port}", "--out", str(out), "--logs", str(logs), "--repeats", "2"])
        assert fake.wait_for("mode AUTO.LAND"), fake.lines
    assert code == 0
    identified = json.loads(ubnav.Scenario.from_toml(dict(builtin_scenarios())["paper-five-obstacles"] + out.read_text()).to_json())
    # Table 1's actions all keep the start's heading: the turns are not flown, the heading table
    # is the scenario's (and says so).
    steps = {"velocity": ["forward", "backward", "left", "right"], "altitude": ["climb", "descend"]}
    steps = {loop: names + [f"{name}-2" for name in names] for loop, names in steps.items()}
    assert sorted(p.stem for p in logs.glob("*.csv")) == sorted(steps["velocity"] + steps["altitude"])
    assert "# heading: the scenario's own table, not flown" in out.read_text()
    assert "over 2 rounds of the manoeuvres" in out.read_text()
    for loop, names in steps.items():
        responses = []
        for name in names:
            response = identify(ubnav.load_scenario(path), logs / f"{name}.csv", loop)[loop]
            assert response[5] > 0.5 and response[-1] > 0.9, (name, response)
            responses.append(response)
        mean = [sum(r[k] for r in responses) / len(responses) for k in range(len(responses[0]))]
        assert identified["step_response"][loop] == pytest.approx(mean, abs=1e-3), loop
    sensors = identified["sensors"]
    assert sensors["velocity_sd"] < 0.01 and sensors["heading_sd_deg"] < 0.1 and sensors["altitude_sd"] < 0.01, sensors


def test_an_identification_stopped_by_a_lost_link_keeps_the_logs_flown(tmp_path: Path, capsys):
    # The link is cut 25 s after arming: after the hover and the first steps, before the last.
    path = identify_scenario(tmp_path)
    port, logs = free_port(), tmp_path / "logs"
    with fake_px4(path, FAR, port, "--cut-link-at", "25.0"):
        code = main(["identify", str(path), "--vehicle", f"udp:127.0.0.1:{port}", "--out", str(tmp_path / "tables.toml"), "--logs", str(logs)])
    assert code != 0 and not (tmp_path / "tables.toml").exists()
    assert f"the logs of the steps flown are in {logs}" in capsys.readouterr().err
    flown = sorted(p.stem for p in logs.glob("*.csv"))
    assert "forward" in flown and len(flown) < 6, flown
    rows = (logs / "forward.csv").read_text().splitlines()
    assert rows[0] == "time,reference,measured" and len(rows) > 100


def test_an_interrupted_identification_says_where_its_logs_are(tmp_path: Path, capsys, monkeypatch):
    # The core's KeyboardInterrupt carries what was done; the command prints it, exit 130.
    def interrupted(scenario, connection, logs=None, repeats=1):
        raise KeyboardInterrupt(f"the manoeuvres were interrupted; the vehicle was told to land (the logs of the steps flown are in {logs})")

    monkeypatch.setattr("ubnav.cli.identify_vehicle", interrupted)
    code = main(["identify", "paper-five-obstacles", "--vehicle", "udp:127.0.0.1:14540", "--logs", str(tmp_path / "logs")])
    err = capsys.readouterr().err
    assert code == 130 and "interrupted: the manoeuvres were interrupted" in err and f"the logs of the steps flown are in {tmp_path / 'logs'}" in err, err


def test_identify_refuses_a_bad_vehicle_or_two_sources(tmp_path: Path, capsys):
    assert main(["identify", "paper-five-obstacles", "--vehicle", "udp:127.0.0.1:70000"]) == 2
    assert "port `70000` must be a number from 1 to 65535" in capsys.readouterr().err
    log = tmp_path / "step.csv"
    log.write_text("time,reference,measured\n0,0,0\n")
    assert main(["identify", "paper-five-obstacles", "--vehicle", "udp:127.0.0.1:14540", "--log", str(log)]) == 2
    assert "either --vehicle or --log" in capsys.readouterr().err
    for option, value in (("--repeats", "1"), ("--logs", str(tmp_path / "logs"))):
        assert main(["identify", "paper-five-obstacles", option, value]) == 2
        assert f"{option} needs --vehicle" in capsys.readouterr().err
    # Checked before connecting; a negative count is the same error, not an overflow.
    scenario = ubnav.load_scenario("paper-five-obstacles")
    for repeats in (0, 11, -1):
        with pytest.raises(ValueError, match=f"repeats must be 1 to 10 rounds of the manoeuvres, not {repeats}"):
            ubnav._core.identify_vehicle(scenario, "udp:127.0.0.1:9", repeats=repeats)
    with pytest.raises(SystemExit):
        main(["identify", "paper-five-obstacles", "--vehicle", "udp:127.0.0.1:14540", "--repeats", "11"])
    assert "--repeats: must be a whole number from 1 to 10, got 11" in capsys.readouterr().err
