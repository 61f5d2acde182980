"""A fake PX4 (or, with ``--autopilot ardupilot``, ArduCopter) multirotor for the tests: ubnav's own
simulator (``ubnav._core.SimVehicle``) behind a MAVLink interface written with pymavlink,
independent of the driver's Rust ``mavlink`` crate.

It behaves like PX4 in the parts ubnav uses:
- a 1 Hz HEARTBEAT (quadrotor, PX4 autopilot, custom mode = main mode << 16 | sub mode << 24,
  the armed flag in the base mode) and telemetry at 50 Hz: ATTITUDE, LOCAL_POSITION_NED,
  GLOBAL_POSITION_INT (around PX4 SITL's home), a downward DISTANCE_SENSOR; SYS_STATUS and
  EXTENDED_SYS_STATE at 1 Hz;
- COMMAND_LONG with COMMAND_ACK: DO_SET_MODE (OFFBOARD is refused unless setpoints stream),
  COMPONENT_ARM_DISARM (refused with ``--deny-arm``), NAV_TAKEOFF, NAV_LAND; others unsupported;
- OFFBOARD flies SET_POSITION_TARGET_LOCAL_NED velocities (LOCAL_NED or BODY_NED, absolute yaw)
  with its own velocity loops, or SET_ATTITUDE_TARGET body rates and absolute thrust; without a
  setpoint for 0.5 s it falls back to AUTO.LOITER (hold); MAV_CMD_SET_MESSAGE_INTERVAL is accepted;
- the cameras' detections as LANDING_TARGET (docs/vehicles.md): AR tags with target_num = tag id
  and the tag's position relative to the vehicle in BODY_FRD; the search target as target_num
  255 with the image cell's camera angles.

As ArduCopter it differs where ArduCopter does: the heartbeat's autopilot is ARDUPILOTMEGA and its
custom mode the copter mode number (GUIDED 4, LOITER 5, LAND 9, STABILIZE 0); GUIDED is accepted
without streaming setpoints; on the ground, armed, it flies nothing until NAV_TAKEOFF (accepted in
GUIDED on the ground only: a simplification, ArduCopter also takes off from its other
altitude-holding modes), climbs to that altitude ignoring setpoints, then follows them; a mode
change drops the take-off and a disarm needs a new one; without a setpoint
for 3 s (GUID_TIMEOUT) it stops and holds, staying in GUIDED; the yaw of a BODY_NED setpoint is
relative to the current heading, and the thrust of SET_ATTITUDE_TARGET a climb-rate demand (0.5
holds). What the fake does not show (the real ArduCopter's 30-40 s before it can arm, its
telemetry only on request) the SITL tests (tests/test_sitl.py) do.

A cut link (``--cut-link-at T`` seconds after arming, or SIGUSR1 to toggle) stops every message
in both directions. The frame conversions here are written out independently of
``ubnav_core::frames``, so the tests check the driver's against them.

Usage: python tests/fake_px4.py SCENARIO --target X,Y,Z --to PORT [--to PORT ...]
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

import ubnav  # noqa: E402
from ubnav._core import SimVehicle, UavModel  # noqa: E402

MAV = mavutil.mavlink
DT = 0.01
GRAVITY = 9.81
TELEMETRY_EVERY = 2  # ticks: 50 Hz
OFFBOARD_TIMEOUT = 0.5  # s, PX4's COM_OF_LOSS_T default
SEARCH_TARGET_NUM = 255
# PX4 custom modes: main mode, sub mode.
OFFBOARD = (6, 0)
LOITER = (4, 3)
TAKEOFF = (4, 2)
LAND = (4, 6)
POSCTL = (3, 0)
MODE_NAMES = {OFFBOARD: "OFFBOARD", LOITER: "AUTO.LOITER", TAKEOFF: "AUTO.TAKEOFF", LAND: "AUTO.LAND", POSCTL: "POSCTL"}
HOME = (47.397742, 8.545594)  # PX4 SITL's default home
EARTH_RADIUS = 6378137.0
# The fake autopilot's velocity and heading loops (rad/s per m/s, 1/s).
KP_VELOCITY, KD_VELOCITY, KP_HEADING = 6.0, 1.0, 8.0
LAND_SPEED = 0.5


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class Px4:
    """PX4's modes, as (main mode, sub mode), and its external-control rules."""

    autopilot = MAV.MAV_AUTOPILOT_PX4
    control, land, initial = OFFBOARD, LAND, POSCTL
    after_landing = LOITER
    names = MODE_NAMES
    # Without a setpoint for this long the autopilot leaves external control (s).
    setpoint_timeout = OFFBOARD_TIMEOUT
    needs_stream = True  # OFFBOARD is refused unless setpoints stream
    guided_takeoff = False
    relative_body_yaw = False

    # SET_ATTITUDE_TARGET's thrust is absolute: MPC_THR_HOVER hovers, more accelerates upwards.
    absolute_thrust = True

    @staticmethod
    def custom_mode(mode) -> int:
        main, sub = mode
        return main << 16 | sub << 24

    @staticmethod
    def requested(msg):
        return (int(msg.param2), int(msg.param3))


class ArduCopter:
    """ArduCopter's flight modes (copter mode numbers) and GUIDED's rules."""

    autopilot = MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
    control, land, initial = 4, 9, 0
    after_landing = 9  # disarmed, still in LAND
    names = {4: "GUIDED", 5: "LOITER", 9: "LAND", 0: "STABILIZE"}
    setpoint_timeout = 3.0  # GUID_TIMEOUT's default
    needs_stream = False
    guided_takeoff = True
    relative_body_yaw = True  # BODY_NED yaw is relative to the current heading
    absolute_thrust = False

    @staticmethod
    def climb_of_thrust(thrust: float, cfg: dict) -> float:
        """SET_ATTITUDE_TARGET's thrust is a climb-rate demand: 0.5 holds, 1 climbs at
        WPNAV_SPEED_UP, 0 descends at WPNAV_SPEED_DN."""
        up, down = cfg["ardupilot_climb_up"], cfg["ardupilot_climb_down"]
        return (thrust - 0.5) * 2.0 * (up if thrust >= 0.5 else down)

    @staticmethod
    def custom_mode(mode) -> int:
        return mode

    @staticmethod
    def requested(msg):
        return int(msg.param2)


AUTOPILOTS = {"px4": Px4, "ardupilot": ArduCopter}


class FakePx4:
    def __init__(self, args: argparse.Namespace) -> None:
        scenario = ubnav.load_scenario(args.scenario)
        summary = json_scenario(scenario)
        self.mavlink_cfg = summary["mavlink"]
        start = summary["uav"]["start"]
        self.origin = self.mavlink_cfg.get("origin") or [start[0], start[1], 0.0]
        self.heading0 = math.radians(summary["uav"]["heading_deg"])
        target = tuple(float(v) for v in args.target.split(","))
        self.model = UavModel(scenario, target)
        self.sim = SimVehicle(scenario, tuple(self.origin), self.heading0, target, args.seed)
        self.links = [mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1) for port in args.to]
        self.deny_arm = args.deny_arm
        self.cut_link_at = args.cut_link_at
        self.tag_offset = [float(v) for v in args.tag_offset.split(",")] if args.tag_offset else [0.0, 0.0]
        self.local_offset = [float(v) for v in args.local_offset.split(",")] if args.local_offset else [0.0, 0.0]
        self.profile = AUTOPILOTS[args.autopilot]
        self.silent = False
        self.armed = False
        # ArduCopter: the NAV_TAKEOFF altitude while climbing to it, None before and after.
        self.climbing_to: float | None = None
        self.taken_off = False
        self._mode = self.profile.initial
        self.setpoint = None
        self.setpoint_times: list[float] = []
        self.readings = self.sim.tick(0.0)
        self.climb = 0.0
        self.last_forward = (0.0, 0.0)
        self.armed_at = None
        self.boot = time.monotonic()

    @property
    def mode(self) -> tuple[int, int]:
        return self._mode

    @mode.setter
    def mode(self, mode: tuple[int, int]) -> None:
        """Mode changes are printed, for the tests to follow."""
        if mode != self._mode:
            x, y, z = self.sim.truth()[:3]
            print(f"mode {self.profile.names.get(mode, mode)}", flush=True)
            print(f"pose {x:.3f} {y:.3f} {z:.3f}", flush=True)
            if mode != self.profile.control:
                self.climbing_to = None  # ArduCopter drops a take-off when the mode changes
        self._mode = mode

    # ---- link -------------------------------------------------------------------------------

    def send(self, build) -> None:
        if self.silent:
            return
        for link in self.links:
            build(link.mav)

    def receive(self) -> None:
        for link in self.links:
            while (msg := link.recv_match(blocking=False)) is not None:
                if not self.silent:
                    self.handle(msg)

    def handle(self, msg) -> None:
        kind = msg.get_type()
        now = time.monotonic()
        if kind in ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET"):
            self.setpoint = msg
            self.setpoint_times = [t for t in self.setpoint_times if now - t < 1.0] + [now]
        elif kind == "COMMAND_LONG":
            self.ack(msg.command, self.command(msg))

    def ack(self, command: int, result: int) -> None:
        self.send(lambda m: m.command_ack_send(command, result))

    def streaming(self) -> bool:
        """PX4 accepts OFFBOARD only while setpoints arrive at more than 2 Hz."""
        now = time.monotonic()
        return len([t for t in self.setpoint_times if now - t < 1.0]) > 2 and now - self.setpoint_times[-1] < OFFBOARD_TIMEOUT

    def setpoint_fresh(self) -> bool:
        return bool(self.setpoint_times) and time.monotonic() - self.setpoint_times[-1] <= self.profile.setpoint_timeout

    def command(self, msg) -> int:
        c = msg.command
        if c == MAV.MAV_CMD_DO_SET_MODE:
            mode = self.profile.requested(msg)
            if mode == self.profile.control and self.profile.needs_stream and not self.streaming():
                return MAV.MAV_RESULT_DENIED
            self.mode = mode
            return MAV.MAV_RESULT_ACCEPTED
        if c == MAV.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1 and self.deny_arm:
                return MAV.MAV_RESULT_DENIED
            self.armed = msg.param1 == 1
            if not self.armed:
                self.on_ground()
            print("armed" if self.armed else "disarmed", flush=True)
            self.armed_at = time.monotonic() if self.armed else None
            return MAV.MAV_RESULT_ACCEPTED
        if c == MAV.MAV_CMD_NAV_TAKEOFF:
            if not self.profile.guided_takeoff:
                self.mode, self.takeoff_altitude = TAKEOFF, msg.param7
                return MAV.MAV_RESULT_ACCEPTED
            if self.mode != self.profile.control or not self.armed or self.sim.truth()[2] > 0.05:
                return MAV.MAV_RESULT_DENIED  # the fake takes off in GUIDED, armed, on the ground
            self.climbing_to = msg.param7
            print("takeoff", flush=True)
            return MAV.MAV_RESULT_ACCEPTED
        if c == MAV.MAV_CMD_NAV_LAND:
            self.mode = self.profile.land
            return MAV.MAV_RESULT_ACCEPTED
        if c == MAV.MAV_CMD_SET_MESSAGE_INTERVAL:
            return MAV.MAV_RESULT_ACCEPTED  # the fake streams everything at 50 Hz anyway
        return MAV.MAV_RESULT_UNSUPPORTED

    # ---- flight -----------------------------------------------------------------------------

    def on_ground(self) -> None:
        """Disarmed: a later flight needs a new take-off."""
        self.climbing_to, self.taken_off = None, False

    def rates_for_velocity(self, forward: float, left: float, heading: float) -> tuple[float, float, float]:
        """The fake autopilot's velocity loops (PD on the velocity, P on the heading)."""
        x, y, z, h, vf, vl = self.sim.truth()
        (pf, pl) = self.last_forward
        self.last_forward = (vf, vl)
        pitch = KP_VELOCITY * (forward - vf) - KD_VELOCITY * (vf - pf) / DT
        roll = KP_VELOCITY * (left - vl) - KD_VELOCITY * (vl - pl) / DT
        return pitch, roll, KP_HEADING * wrap(heading - h)

    def velocity_setpoint(self, sp, heading: float) -> tuple[float, float, float, float]:
        """LOCAL_NED: North, East, Down velocities and an absolute yaw (from North towards East);
        BODY_NED: forward, right, down, its yaw absolute on PX4 and relative to the current heading
        on ArduCopter."""
        yaw_heading = math.pi / 2 - sp.yaw
        if sp.coordinate_frame == MAV.MAV_FRAME_LOCAL_NED:
            east, north = sp.vy, sp.vx
            forward = math.cos(heading) * east + math.sin(heading) * north
            left = -math.sin(heading) * east + math.cos(heading) * north
        else:
            forward, left = sp.vx, -sp.vy
            if self.profile.relative_body_yaw:
                yaw_heading = heading - sp.yaw
        pitch, roll, yaw = self.rates_for_velocity(forward, left, yaw_heading)
        return pitch, roll, yaw, -sp.vz

    def control(self) -> tuple[float, float, float, float]:
        """This tick's (pitch rate, roll rate, yaw rate, climb rate) for the simulator; the
        climb rate is kept for an absolute thrust to accelerate from."""
        out = self.commanded()
        self.climb = out[3]
        return out

    def climb_of_thrust(self, thrust: float) -> float:
        """The climb rate SET_ATTITUDE_TARGET's thrust makes: an absolute thrust (PX4) is an
        acceleration, g (thrust / hover_thrust - 1); ArduCopter's a climb-rate demand."""
        if not self.profile.absolute_thrust:
            return self.profile.climb_of_thrust(thrust, self.mavlink_cfg)
        return self.climb + GRAVITY * (thrust / self.mavlink_cfg["hover_thrust"] - 1.0) * DT

    def commanded(self) -> tuple[float, float, float, float]:
        x, y, z, h, _, _ = self.sim.truth()
        if self.mode == self.profile.control and self.climbing_to is not None:
            pitch, roll, yaw = self.rates_for_velocity(0.0, 0.0, h)
            return pitch, roll, yaw, max(-1.0, min(1.0, 2.0 * (self.climbing_to - z)))
        ignores_setpoints = self.profile.guided_takeoff and not self.taken_off
        if self.mode == self.profile.control and self.setpoint is not None and self.setpoint_fresh() and not ignores_setpoints:
            sp = self.setpoint
            if sp.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                return self.velocity_setpoint(sp, h)
            # The thrust model of [mavlink]; FRD body rates (about forward, right, down), or,
            # when the rates are ignored, a level attitude at the quaternion's yaw (held by the
            # fake's velocity loops, which level the vehicle).
            climb = self.climb_of_thrust(sp.thrust)
            if sp.type_mask & MAV.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
                return -sp.body_pitch_rate, -sp.body_roll_rate, -sp.body_yaw_rate, climb
            w, _, _, z_q = sp.q
            pitch, roll, yaw = self.rates_for_velocity(0.0, 0.0, math.pi / 2 - 2.0 * math.atan2(z_q, w))
            return pitch, roll, yaw, climb
        if self.mode == self.profile.land:
            pitch, roll, yaw = self.rates_for_velocity(0.0, 0.0, h)
            return pitch, roll, yaw, -LAND_SPEED
        if self.mode == TAKEOFF:
            pitch, roll, yaw = self.rates_for_velocity(0.0, 0.0, h)
            return pitch, roll, yaw, max(-1.0, min(1.0, 2.0 * (self.takeoff_altitude - z)))
        # Hold (AUTO.LOITER, LOITER, GUIDED without fresh setpoints, the other modes): stop and
        # keep the altitude.
        pitch, roll, yaw = self.rates_for_velocity(0.0, 0.0, h)
        return pitch, roll, yaw, 0.0

    def step(self) -> None:
        if self.mode == OFFBOARD and not self.setpoint_fresh():
            self.mode = LOITER  # PX4's offboard-loss failsafe: hold position
        if not self.armed:
            return
        if self.climbing_to is not None and abs(self.sim.truth()[2] - self.climbing_to) < 0.05:
            self.climbing_to, self.taken_off = None, True
        pitch, roll, yaw, climb = self.control()
        z = self.sim.truth()[2]
        if z <= 0.02 and climb <= 0.0:
            if self.mode == self.profile.land:
                self.armed, self.mode = False, self.profile.after_landing  # landed: the autopilot disarms
                self.on_ground()
                print("landed", flush=True)
            return  # on the ground
        self.sim.send(pitch, roll, yaw, climb)
        self.readings = self.sim.tick(DT)

    # ---- telemetry --------------------------------------------------------------------------

    def heartbeat(self) -> None:
        base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        state = MAV.MAV_STATE_ACTIVE if self.armed else MAV.MAV_STATE_STANDBY
        custom = self.profile.custom_mode(self.mode)
        self.send(lambda m: m.heartbeat_send(MAV.MAV_TYPE_QUADROTOR, self.profile.autopilot, base, custom, state))
        self.send(lambda m: m.sys_status_send(0, 0, 0, 500, 12000, -1, 90, 0, 0, 0, 0, 0, 0))
        z = self.sim.truth()[2]
        landed = MAV.MAV_LANDED_STATE_IN_AIR if self.armed and z > 0.05 else MAV.MAV_LANDED_STATE_ON_GROUND
        self.send(lambda m: m.extended_sys_state_send(MAV.MAV_VTOL_STATE_UNDEFINED, landed))

    def telemetry(self) -> None:
        t_ms = int((time.monotonic() - self.boot) * 1000)
        x, y, z, _, _, _ = self.sim.truth()
        r = self.readings
        h = r["heading"]
        # Body (forward, left) → world (x East, y North) → NED.
        vx = math.cos(h) * r["forward_velocity"] - math.sin(h) * r["lateral_velocity"]
        vy = math.sin(h) * r["forward_velocity"] + math.cos(h) * r["lateral_velocity"]
        north, east, down = y - self.origin[1] + self.local_offset[0], x - self.origin[0] + self.local_offset[1], self.origin[2] - z
        yaw = wrap(math.pi / 2 - h)
        self.send(lambda m: m.attitude_send(t_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0))
        self.send(lambda m: m.local_position_ned_send(t_ms, north, east, down, vy, vx, -self.climb))
        lat = HOME[0] + math.degrees(north / EARTH_RADIUS)
        lon = HOME[1] + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(HOME[0]))))
        hdg = int(math.degrees(yaw) % 360 * 100)
        self.send(lambda m: m.global_position_int_send(t_ms, int(lat * 1e7), int(lon * 1e7), int((488.0 + z) * 1000), int(z * 1000), int(vy * 100), int(vx * 100), 0, hdg))
        distance = max(0, int(round(r["altitude"] * 100)))
        self.send(lambda m: m.distance_sensor_send(t_ms, 0, 400, distance, MAV.MAV_DISTANCE_SENSOR_ULTRASOUND, 0, MAV.MAV_SENSOR_ROTATION_PITCH_270, 0))
        self.detections(t_ms * 1000, h)

    def detections(self, t_us: int, heading: float) -> None:
        r = self.readings
        if r["tag_fix"] is not None:
            tag, (px, py, pz) = r["tag_fix"]
            px, py = px + self.tag_offset[0], py + self.tag_offset[1]
            cx, cy, cz = self.model.tag_center(tag)
            dx, dy, dz = cx - px, cy - py, cz - pz
            ahead = math.cos(heading) * dx + math.sin(heading) * dy
            left = -math.sin(heading) * dx + math.cos(heading) * dy
            # FRD: forward, right, down.
            self.send(lambda m: m.landing_target_send(t_us, tag, MAV.MAV_FRAME_BODY_FRD, 0.0, 0.0, math.sqrt(dx * dx + dy * dy + dz * dz), 0.0, 0.0, ahead, -left, -dz, [1.0, 0.0, 0.0, 0.0], MAV.LANDING_TARGET_TYPE_VISION_FIDUCIAL, 1))
        if r["target_in_image"] is not None:
            ax, ay = self.model.image_cell_angles(r["target_in_image"])
            self.send(lambda m: m.landing_target_send(t_us, SEARCH_TARGET_NUM, MAV.MAV_FRAME_BODY_FRD, ax, ay, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], MAV.LANDING_TARGET_TYPE_VISION_OTHER, 0))

    # ---- main loop --------------------------------------------------------------------------

    def run(self) -> None:
        signal.signal(signal.SIGUSR1, lambda *_: setattr(self, "silent", not self.silent))
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
        start = time.monotonic()
        tick = 0
        while True:
            if self.cut_link_at is not None and self.armed_at is not None and time.monotonic() - self.armed_at >= self.cut_link_at:
                self.silent, self.cut_link_at = True, None
                print("link cut", flush=True)
            self.receive()
            # The simulator keeps to the wall clock even when this process is slowed down:
            # missed ticks are caught up, so the vehicle's speeds hold in real time.
            due = int((time.monotonic() - start) / DT) + 1
            while tick < due:
                self.step()
                if tick % 100 == 0:
                    self.heartbeat()
                tick += 1
            self.telemetry()
            time.sleep(max(0.0, start + (tick + TELEMETRY_EVERY - 1) * DT - time.monotonic()))


def json_scenario(scenario) -> dict:
    import json

    return json.loads(scenario.to_json())


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenario")
    p.add_argument("--target", required=True, metavar="X,Y,Z")
    p.add_argument("--to", type=int, action="append", required=True, metavar="PORT", help="send to 127.0.0.1:PORT (repeatable)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--autopilot", choices=sorted(AUTOPILOTS), default="px4", help="whose MAVLink dialect and mode rules to follow")
    p.add_argument("--deny-arm", action="store_true", help="refuse to arm")
    p.add_argument("--tag-offset", metavar="DX,DY", help="report AR tags as if the vehicle were offset by this (a mis-surveyed tag)")
    p.add_argument("--local-offset", metavar="NORTH,EAST", help="the local position the vehicle boots at (an estimator whose origin is elsewhere)")
    p.add_argument("--cut-link-at", type=float, metavar="S", help="cut the link S seconds after arming")
    FakePx4(p.parse_args(argv)).run()


if __name__ == "__main__":
    main()
