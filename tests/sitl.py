"""The real autopilots for the tests: ArduCopter and PX4 (SIH) software-in-the-loop binaries, each
run in its own network namespace (``unshare -n``; the programs under test join it with
``nsenter``), and the checks of a flown mission against an independent observer.

The binaries are found under ``../shared/sitl/`` from the project's root (its README says how they
were built), or where these environment variables point:
- ``UBNAV_SITL_DIR``: a directory laid out as ``../shared/sitl/`` (``ardupilot/arducopter``,
  ``ardupilot/copter.parm``, ``px4/bin/px4``, ``px4/etc``);
- ``UBNAV_ARDUCOPTER``: the ArduCopter SITL binary (its ``copter.parm`` beside it);
- ``UBNAV_PX4``: the PX4 SITL directory (``bin/px4``, ``etc``).

``UBNAV_ARDUCOPTER_PARAMETERS`` and ``UBNAV_PX4_PARAMETERS`` name further parameter files
(``NAME VALUE`` lines; several joined by ``os.pathsep``) set over ubnav's own for that autopilot,
for trying a parameter without editing the committed files.
"""

from __future__ import annotations

import bisect
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT
from fake_px4 import ArduCopter, Px4, wrap

SITL_DIR = Path(os.environ.get("UBNAV_SITL_DIR", ROOT.parent / "shared" / "sitl"))
ARDUCOPTER = Path(os.environ.get("UBNAV_ARDUCOPTER", SITL_DIR / "ardupilot" / "arducopter"))
PX4_DIR = Path(os.environ.get("UBNAV_PX4", SITL_DIR / "px4"))
CAMERA = ROOT / "tests" / "sitl_camera.py"
# ubnav's parameters for ArduCopter, over its copter.parm (the file says why).
ARDUCOPTER_PARAMETERS = ROOT / "tests" / "sitl_arducopter.parm"
# ubnav's parameters for PX4 SIH, set at boot (the file says why).
PX4_PARAMETERS = ROOT / "tests" / "sitl_px4.parm"
# The SITL's own GPS-denied set (no GPS; EKF on optical flow, rangefinder, barometer, compass).
ARDUCOPTER_GPS_DENIED = ARDUCOPTER.parent / "gps-denied.parm"
# ubnav's parameters for it on top of both (the file says why), and the tables identified on it.
ARDUCOPTER_GPS_DENIED_PARAMETERS = ROOT / "tests" / "sitl_arducopter_gps_denied.parm"
ARDUCOPTER_GPS_DENIED_STEP_RESPONSE = ROOT / "tests" / "sitl_arducopter_gps_denied_step_response.toml"


def extra_parameters(kind: str) -> tuple[Path, ...]:
    """The parameter files ``UBNAV_ARDUCOPTER_PARAMETERS`` or ``UBNAV_PX4_PARAMETERS`` names,
    each checked to exist (a mistyped path would silently fly the committed set)."""
    names = os.environ.get(f"UBNAV_{kind.upper()}_PARAMETERS", "")
    paths = tuple(Path(name) for name in names.split(os.pathsep) if name)
    absent = [str(p) for p in paths if not p.is_file()]
    if absent:
        raise FileNotFoundError(f"UBNAV_{kind.upper()}_PARAMETERS: no parameter file {', '.join(absent)}")
    return paths


def missing(kind: str) -> str | None:
    """Why the SITL tests of ``kind`` ("arducopter", "px4") cannot run here, or None."""
    binary = ARDUCOPTER if kind == "arducopter" else PX4_DIR / "bin" / "px4"
    if not binary.is_file():
        return f"no {kind} SITL binary at {binary} (set UBNAV_SITL_DIR, UBNAV_ARDUCOPTER or UBNAV_PX4; docs/vehicles.md)"
    for tool in ("unshare", "nsenter", "ip"):
        if shutil.which(tool) is None:
            return f"`{tool}` is not installed: the SITL runs in its own network namespace"
    if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
        return "`unshare -n` is not permitted here (the SITL tests need their own network namespace; run as root)"
    return None


def parameters(path: Path) -> list[tuple[str, str]]:
    """The ``NAME VALUE`` lines of a parameter file (ArduPilot's .parm format; # comments)."""
    lines = (line.split("#", 1)[0].split() for line in path.read_text().splitlines())
    return [(words[0], words[1]) for words in lines if words]


def px4_commands(bin_dir: Path) -> Path:
    """PX4's start-up scripts run its modules as `px4-NAME` commands, links to the `px4` binary
    (a copy of the SITL directory may hold them as plain files): made here as symbolic links."""
    bin_dir.mkdir(parents=True, exist_ok=True)
    for entry in (PX4_DIR / "bin").iterdir():
        link = bin_dir / entry.name
        if not link.exists():
            command_link = entry.name.startswith("px4-") and entry.stat().st_size < 8 and entry.read_text().strip() == "px4"
            link.symlink_to(PX4_DIR / "bin" / "px4" if command_link else entry)
    return bin_dir


class Autopilot:
    """One SITL autopilot in its own network namespace, started in ``workdir``."""

    def __init__(self, kind: str, instance: int, workdir: Path, defaults: tuple[Path, ...] = ()) -> None:
        self.kind, self.instance = kind, instance
        workdir.mkdir(parents=True, exist_ok=True)
        self.log_path = workdir / "autopilot.log"
        if kind == "arducopter":
            parms = ",".join(str(p) for p in (ARDUCOPTER.parent / "copter.parm", *defaults))
            program = f"exec {ARDUCOPTER} --model + --speedup 1 --defaults {parms} -I{instance} --serial1 tcp:1"
            self.connection = f"tcp:127.0.0.1:{5760 + 10 * instance}"
            # SERIAL1 (--serial1 tcp:1): port 5761 + 10 N, opened once SERIAL0 has a client.
            self.observer = f"tcp:127.0.0.1:{5761 + 10 * instance}"
        else:
            bin_dir = px4_commands(workdir / "bin")
            # PX4's rcS sets each PX4_PARAM_NAME=VALUE of its environment after the airframe's defaults.
            settings = " ".join(f"PX4_PARAM_{name}={value}" for path in defaults for name, value in parameters(path))
            # -i N: PX4's daemon socket and lock are /tmp/px4-*-N, shared by every network namespace,
            # so PX4s running side by side need different instances; N adds N to its ports (and its
            # system id is N + 1).
            program = f"PATH={bin_dir}:$PATH {settings} PX4_SIM_MODEL=sihsim_quadx PX4_SIMULATOR=sihsim exec {bin_dir / 'px4'} -d -i {instance} {PX4_DIR / 'etc'}"
            self.connection = f"udp:127.0.0.1:{14540 + instance}"
            self.observer = "udpin:127.0.0.1:14550"
        # The simulator's true state apart from the autopilot's estimate: PX4 SIH sends it to a port of
        # its own, ArduCopter's SITL sends SIM_STATE on the observer's link when asked.
        self.truth = f"udpin:127.0.0.1:{19410 + instance}" if kind == "px4" else "link"
        with open(self.log_path, "w") as log:
            self.process = subprocess.Popen(["unshare", "-n", "sh", "-c", f"ip link set lo up && {program}"], cwd=workdir, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        time.sleep(0.5)

    def inside(self, command: list[str], **kwargs) -> subprocess.Popen:
        """``command`` in the autopilot's network namespace (the autopilot's process is the
        namespace's first)."""
        return subprocess.Popen(["nsenter", "-t", str(self.process.pid), "-n", "--", *command], **kwargs)

    def signal(self, sig: int) -> None:
        os.kill(self.process.pid, sig)

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGCONT)
            self.process.kill()
        self.process.wait()


def ubnav_command(*args: str) -> list[str]:
    """``ubnav ARGS`` with SIGINT's default restored: a background job of a script (a CI runner)
    ignores SIGINT otherwise, and the Ctrl-C tests send it."""
    return ["env", "--default-signal=INT", sys.executable, "-m", "ubnav", *args]


class Observer:
    """tests/sitl_camera.py on the autopilot's second link: the cameras and the pose record."""

    def __init__(self, autopilot: Autopilot, scenario: Path, target, origin, out: Path) -> None:
        self.out = out
        command = [sys.executable, str(CAMERA), str(scenario), f"--target={','.join(map(str, target))}", f"--origin={','.join(map(str, origin))}", "--connect", autopilot.observer, "--out", str(out)] + ([f"--truth={autopilot.truth}"] if autopilot.truth else [])
        self.log = open(out.with_suffix(".log"), "w")
        self.process = autopilot.inside(command, stdout=self.log, stderr=subprocess.STDOUT, env=os.environ | {"PYTHONPATH": str(ROOT / "tests")})

    def poses(self) -> list[dict]:
        if not self.out.exists():
            return []
        lines = self.out.read_text().splitlines()
        return [json.loads(line) for line in lines if line.endswith("}")]

    def wait_for(self, condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            poses = self.poses()
            if poses and condition(poses[-1]):
                return True
            time.sleep(0.5)
        return False

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.log.close()


# The altitude loop for a SITL autopilot's climb-rate response, which lags the built-in
# simulator's: with the paper's kp of 4 /s the altitude oscillated by ±0.3 m on ArduCopter with
# its default climb shaping; with tests/sitl_arducopter.parm's, kp 1.9 settles a 0.3 m step within
# the action (1.5 reached 0.72 of it on the defaults). PX4 keeps 1.5.
CONTROL = {"arducopter": "\n[control.altitude]\nkp = 1.9\n", "px4": "\n[control.altitude]\nkp = 1.5\n"}
# The rounds of manoeuvres `ubnav identify --vehicle` flies on each SITL: PX4's single lateral
# velocity steps scatter (sd 0.04-0.10 at the action's end) with its lateral velocity estimate.
IDENTIFY_REPEATS = {"arducopter": 1, "px4": 4}
# The [step_response] tables and hover noise `ubnav identify --vehicle` measured on a SITL, which
# its missions fly with (PX4's do not settle within an action yet: none).
STEP_RESPONSES = {"arducopter": ROOT / "tests" / "sitl_arducopter_step_response.toml"}


# The rates path closes the altitude loop on thrust, whose hover value is the airframe's, not
# exactly the scenario's mavlink.hover_thrust: it needs the integral (PX4 held 0.58 m of 0.7 without).
RATES_CONTROL = "\n[control.altitude]\nkp = 1.5\nki = 1.0\n"


def mission_scenario(path: Path, base: str, origin, extra: str = "", control: str = "") -> Path:
    """The built-in scenario ``base`` flown from where the vehicle stands (its autopilot's local
    origin put at ``origin`` in the world, or, with ``origin`` None, left to the driver to anchor
    at ``uav.start``), with the altitude loop ``control``; ``extra`` goes into [mavlink] or after
    it."""
    text = (ROOT / "scenarios" / f"{base}.toml").read_text()
    fixed = "" if origin is None else f"origin = [{origin[0]:.4f}, {origin[1]:.4f}, {origin[2]:.4f}]\n"
    path.write_text(text + control + "\n[mavlink]\n" + fixed + extra)
    return path


ANCHORED_ORIGIN = re.compile(r"the local origin at \((-?[0-9.]+), (-?[0-9.]+)\) in the world")


def anchored_origin(record: dict) -> tuple[float, float]:
    """Where a mission flown without ``mavlink.origin`` put the autopilot's local origin in the
    world (x, y), by its one ``origin_anchored`` event."""
    details = [e["detail"] for e in record["events"] if e["kind"] == "origin_anchored"]
    assert len(details) == 1, record["events"]
    found = ANCHORED_ORIGIN.search(details[0])
    assert found, details[0]
    return float(found[1]), float(found[2])


def origin_for(start, poses: list[dict], previous_origin) -> tuple[float, float, float]:
    """The local origin that puts the vehicle, standing where the observer saw it last, at the
    scenario's start (on the floor below it)."""
    if not poses:
        return (start[0], start[1], 0.0)
    x, y, _ = poses[-1]["position"]
    return (start[0] - (x - previous_origin[0]), start[1] - (y - previous_origin[1]), 0.0)


def pose_at(poses: list[dict], t: float) -> dict | None:
    """The observed pose nearest the wall-clock time ``t`` (within 0.1 s)."""
    best = min(poses, key=lambda p: abs(p["t"] - t), default=None)
    return best if best is not None and abs(best["t"] - t) < 0.1 else None


# How far a 0.6 m/s step that starts from a hover (or from another direction) must move the vehicle
# the planned way: the SITL autopilots' velocity response lags (ArduCopter covered 0.23-0.33 m in
# the first second from rest), where a step that continues one of the same direction covers
# 0.6 ± 0.2 m.
FROM_REST = 0.2


def airborne_with(poses: list[dict], key: str) -> list[dict]:
    """The poses recorded armed above 0.4 m that carry ``key``."""
    return [p for p in poses if key in p and p["armed"] and p["position"][2] > 0.4]


def velocity_estimate_error(poses: list[dict]) -> tuple[float, float] | None:
    """How far the autopilot's velocity estimate was from the truth while airborne: the rms over
    0.25 s samples of ``estimate_velocity`` minus the rate of the true position over ±0.25 s,
    per world axis (x east, y north; m/s). None without the estimate beside the truth (only PX4
    SIH's observer has both)."""
    flying = airborne_with(poses, "estimate_velocity")
    if len(flying) < 2:
        return None
    times = [p["t"] for p in flying]
    nearest = lambda t: flying[min(bisect.bisect_left(times, t), len(flying) - 1)]  # noqa: E731
    errors: list[tuple[float, float]] = []
    t = times[0] + 0.25
    while t < times[-1] - 0.25:
        before, after, now = nearest(t - 0.25), nearest(t + 0.25), nearest(t)
        span = after["t"] - before["t"]
        if span > 0:
            errors.append(tuple(now["estimate_velocity"][i] - (after["position"][i] - before["position"][i]) / span for i in range(2)))
        t += 0.25
    if not errors:
        return None
    rms = lambda axis: math.sqrt(sum(e[axis] ** 2 for e in errors) / len(errors))  # noqa: E731
    return rms(0), rms(1)


def attitude_estimate_error(poses: list[dict]) -> tuple[float, float, float] | None:
    """How far the autopilot's attitude estimate was from the truth while airborne: the rms of
    the estimated minus the true roll, pitch and heading (degrees). None where the observer
    had no true attitude."""
    flying = airborne_with(poses, "estimate_tilt")
    if not flying:
        return None
    differences = [(p["estimate_tilt"][0] - p["tilt"][0], p["estimate_tilt"][1] - p["tilt"][1], wrap(p["estimate_heading"] - p["heading"])) for p in flying]
    return tuple(math.degrees(math.sqrt(sum(d[i] ** 2 for d in differences) / len(differences))) for i in range(3))


def step_checks(record: dict, scenario_json: dict, poses: list[dict]) -> list[str]:
    """Each flown step against the observer: a forward, backward or roll step moves the vehicle
    0.6 ± 0.2 m the right way (at least FROM_REST when it starts from rest or a turn of
    direction), the heading stays within 3° of the plan's, the altitude within 0.15 m of the
    commanded one at the step's end, and no answer came after its deadline. Returns the problems
    found (empty: all good)."""
    actions = {a["name"]: a for a in scenario_json["actions"]["list"]}
    duration = scenario_json["actions"]["duration"]
    t0 = record["timing"]["takeoff_unix_ns"] / 1e9 + record["flight_start"]
    problems = []
    altitude = record["start"][2]
    steps = record["records"]
    for i, step in enumerate(steps):
        start = t0 + step["time"]
        end = t0 + (steps[i + 1]["time"] if i + 1 < len(steps) else record["flight_time"])
        if step["action"] is None:
            continue
        action = actions[step["action_name"]]
        altitude += action["climb"]
        a, b = pose_at(poses, start), pose_at(poses, end)
        if a is None or b is None:
            problems.append(f"step {i}: no observed pose at its start or end")
            continue
        heading = math.radians(action["heading_deg"])
        for p in (a, b):
            off = math.degrees(abs(wrap(p["heading"] - heading)))
            if off > 3.0:
                problems.append(f"step {i} ({step['action_name']}): heading {math.degrees(p['heading']):.1f}° is {off:.1f}° off the plan's")
        full = end - start >= duration - 0.05 and i + 1 < len(steps)
        if (action["forward"] or action["lateral"]) and full:
            dx, dy = b["position"][0] - a["position"][0], b["position"][1] - a["position"][1]
            speed = math.hypot(action["forward"], action["lateral"])
            # The action's direction in the world: body (forward, left) turned by the heading.
            ux = (math.cos(heading) * action["forward"] - math.sin(heading) * action["lateral"]) / speed
            uy = (math.sin(heading) * action["forward"] + math.cos(heading) * action["lateral"]) / speed
            along = dx * ux + dy * uy
            continues = i > 0 and steps[i - 1]["action_name"] == step["action_name"]
            low = 0.6 - 0.2 if continues else FROM_REST
            if not low <= along <= 0.8:
                problems.append(f"step {i} ({step['action_name']}): moved {along:.2f} m the planned way ({low:.1f} to 0.8 expected)")
        if full and abs(b["position"][2] - altitude) > 0.15:
            problems.append(f"step {i} ({step['action_name']}): altitude {b['position'][2]:.2f} m, commanded {altitude:.2f} m")
    late = [e for e in record["events"] if e["kind"] == "planner_late"]
    if late:
        problems.append(f"{len(late)} plans came after their deadline: {late[:3]}")
    return problems


PILOT = """
import sys, time
from pymavlink import mavutil
link = mavutil.mavlink_connection(sys.argv[1], source_system=253, source_component=190)
link.mav.heartbeat_send(6, 8, 0, 0, 4)
link.wait_heartbeat(timeout=10)
command, params = int(sys.argv[2]), [float(v) for v in sys.argv[3:]]
for _ in range(5):
    link.mav.command_long_send(link.target_system, 1, command, 0, *params, *[0.0] * (7 - len(params)))
    ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
    if ack is not None and ack.command == command:
        sys.exit(0 if ack.result == 0 else ack.result)
sys.exit(99)
"""

# A pilot's hold modes: ArduCopter BRAKE (17); PX4 AUTO.LOITER (main mode 4, sub mode 3). Both
# hold the vehicle without stick input; ArduCopter's LOITER follows the throttle stick, which a
# SITL without a radio holds at its minimum (a vehicle switched to LOITER at 1.5 m descended to
# the ground at 2 m/s).
PILOT_HOLD = {"arducopter": [1, 17, 0], "px4": [1, 4, 3]}
# The HEARTBEAT custom_mode each then reports, by the encodings tests/fake_px4.py's profiles hold.
PILOT_HOLD_MODE = {"arducopter": ArduCopter.custom_mode(PILOT_HOLD["arducopter"][1]), "px4": Px4.custom_mode(tuple(PILOT_HOLD["px4"][1:]))}


def pilot_command(autopilot: Autopilot, command: int, params: list[float]) -> int:
    """A second MAVLink client (a pilot's ground station) sends ``command``: on ArduCopter's
    SERIAL2 (port 5763 + 10 N beside --serial1 tcp:1), on PX4's onboard-payload link (it sends to
    UDP 14030 + N; its ground-station link, which the observer listens to, sends only to 14550);
    returns 0 when it was accepted."""
    address = f"tcp:127.0.0.1:{5763 + 10 * autopilot.instance}" if autopilot.kind == "arducopter" else f"udpin:127.0.0.1:{14030 + autopilot.instance}"
    return autopilot.inside([sys.executable, "-c", PILOT, address, str(command), *map(str, params)]).wait(timeout=30)
