"""The cameras of a SITL vehicle, and an observer of it, on the autopilot's second MAVLink link.

A SITL autopilot simulates the airframe, its IMU, GPS and estimator, but no cameras and no room.
This process stands in for the two cameras of the paper: it reads the vehicle's own position and
attitude from the autopilot (LOCAL_POSITION_NED and ATTITUDE, requested at 50 Hz), puts them in
the world frame with the mission's local origin, and sends what the cameras would see as
LANDING_TARGET (docs/vehicles.md): the search target (target_num 255, the image cell's camera
angles) when the downward camera sees it, and an AR tag (target_num = tag id, its position
relative to the vehicle in BODY_FRD) when the front camera does. The autopilot forwards them to
the link ubnav flies on (both ArduCopter and PX4 forward broadcast messages between links).

With ``--truth`` the pose is the simulator's true one where the autopilot's estimate is not.
PX4 (the SIH simulator's HIL_STATE_QUATERNION on UDP 19410): north and east of SIH's reference
(its SIH_LOC_LAT0 and SIH_LOC_LON0, read from the autopilot), the height above its ground plane
(SIH_LOC_H0; a vehicle that landed can rest a little below it, so the altitude where it stood is
no reference) and the true heading; PX4's height is the barometer's and GNSS's (0.1-0.6 m off the
range to the ground), its position GNSS's (0.2 m noise), its heading its estimator's.
ArduCopter (``link``: the SITL's SIM_STATE, requested on the same link): the altitude above the
ground it stood on when this process started and the heading; without GPS its estimated height
is the barometer's, which sank 0.2 m below the true height (and the rangefinder's) in a
seven-step flight.

It also writes every pose it reads, with the wall-clock time, the mode and the armed flag, one
JSON object a line to ``--out``: the independent record the SITL tests check the mission record
against. The conversions are written out here, independently of ``ubnav_core::frames``.

Usage (inside the autopilot's network namespace):
    python tests/sitl_camera.py SCENARIO --target X,Y,Z --origin X,Y,Z --connect tcp:127.0.0.1:5761 --out poses.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

import ubnav  # noqa: E402
from ubnav._core import UavModel, UavState  # noqa: E402

MAV = mavutil.mavlink
SEARCH_TARGET_NUM = 255
CAMERA_RATE = 20.0  # Hz
TELEMETRY = (MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, MAV.MAVLINK_MSG_ID_ATTITUDE)
EARTH_RADIUS = 6371000.0  # m, as PX4's map projection
SIH_REFERENCE = ("SIH_LOC_LAT0", "SIH_LOC_LON0", "SIH_LOC_H0")


def triple(text: str) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in text.split(","))
    return (x, y, z)


def connect(address: str, timeout: float):
    """The autopilot at ``address``, retried until it answers (an ArduCopter opens its second port
    only once its first has a client)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            link = mavutil.mavlink_connection(address, source_system=254, source_component=MAV.MAV_COMP_ID_CAMERA)
            if link.wait_heartbeat(timeout=5) is not None:
                return link
        except OSError:
            pass
        if time.monotonic() > deadline:
            sys.exit(f"sitl_camera: no autopilot on {address}")
        time.sleep(0.5)


def world_vector(ned) -> tuple[float, float, float]:
    """A NED vector in the world's axes (x east, y north, z up)."""
    north, east, down = ned
    return (east, north, -down)


def world_heading(yaw: float) -> float:
    """A NED yaw (rad, from north towards east) as the world's heading (from +x towards +y):
    90° − yaw."""
    return math.atan2(math.cos(yaw), math.sin(yaw))


def sih_reference(link, timeout: float) -> tuple[float, float, float]:
    """SIH's reference latitude, longitude (deg) and ground-plane altitude (m), its parameters."""
    values: dict[str, float] = {}
    deadline = time.monotonic() + timeout
    while len(values) < len(SIH_REFERENCE):
        if time.monotonic() > deadline:
            sys.exit(f"sitl_camera: the autopilot did not report {', '.join(n for n in SIH_REFERENCE if n not in values)}")
        for name in SIH_REFERENCE:
            if name not in values:
                link.mav.param_request_read_send(link.target_system, link.target_component, name.encode(), -1)
        msg = link.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
        if msg is not None and msg.param_id in SIH_REFERENCE:
            values[msg.param_id] = msg.param_value
    return values["SIH_LOC_LAT0"], values["SIH_LOC_LON0"], values["SIH_LOC_H0"]


class Camera:
    def __init__(self, args: argparse.Namespace) -> None:
        scenario = ubnav.load_scenario(args.scenario)
        self.target = triple(args.target)
        self.model = UavModel(scenario, self.target)
        self.origin = triple(args.origin)
        self.link = connect(args.connect, args.timeout)
        # The simulator's truth on a link of its own (PX4 SIH), or on this one (ArduPilot's SIM_STATE).
        self.truth = mavutil.mavlink_connection(args.truth, source_system=254, source_component=MAV.MAV_COMP_ID_CAMERA) if args.truth not in (None, "link") else None
        self.reference = sih_reference(self.link, args.timeout) if self.truth is not None else None
        self.ground = None  # ArduCopter: the simulator's altitude (m) where the vehicle stood at the start
        self.true_ned, self.true_height, self.true_yaw = None, None, None
        self.true_tilt = None  # (roll, pitch) (rad), where the simulator tells them
        self.out = open(args.out, "a", buffering=1)
        self.ned = None
        self.ned_velocity = None
        self.yaw = None
        self.tilt = None  # the autopilot's estimated (roll, pitch) (rad)
        self.mode, self.armed = None, False
        for message in TELEMETRY + ((MAV.MAVLINK_MSG_ID_SIM_STATE,) if args.truth == "link" else ()):
            self.link.mav.command_long_send(self.link.target_system, self.link.target_component, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 0, message, 20000, 0, 0, 0, 0, 0)

    def world_pose(self) -> tuple[tuple[float, float, float], float]:
        x, y, z = self.in_world(self.ned if self.true_ned is None else self.true_ned)
        z = z if self.true_height is None else self.origin[2] + self.true_height
        yaw = self.yaw if self.true_yaw is None else self.true_yaw
        return (x, y, z), world_heading(yaw)

    def in_world(self, ned) -> tuple[float, float, float]:
        """A local NED position in the world, the local origin at ``--origin``."""
        x, y, z = world_vector(ned)
        return (self.origin[0] + x, self.origin[1] + y, self.origin[2] + z)

    def absorb(self, msg) -> None:
        kind = msg.get_type()
        if msg.get_srcSystem() != self.link.target_system:
            return
        if kind == "LOCAL_POSITION_NED":
            self.ned = (msg.x, msg.y, msg.z)
            self.ned_velocity = (msg.vx, msg.vy, msg.vz)
            self.write()
        elif kind == "ATTITUDE":
            self.yaw, self.tilt = msg.yaw, (msg.roll, msg.pitch)
        elif kind == "HEARTBEAT" and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID:
            self.mode, self.armed = msg.custom_mode, bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "SIM_STATE":
            self.true_state(msg.alt, msg.yaw)
            self.true_tilt = (msg.roll, msg.pitch)

    def absorb_truth(self, msg) -> None:
        if msg.get_type() != "HIL_STATE_QUATERNION":
            return
        latitude, longitude, altitude = self.reference
        north = math.radians(msg.lat * 1e-7 - latitude) * EARTH_RADIUS
        east = math.radians(msg.lon * 1e-7 - longitude) * EARTH_RADIUS * math.cos(math.radians(latitude))
        self.true_ned = (north, east, altitude - msg.alt / 1000.0)
        w, x, y, z = msg.attitude_quaternion
        self.true_yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        self.true_tilt = (math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)), math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x)))))

    def true_state(self, altitude: float, yaw: float) -> None:
        """ArduCopter's SIM_STATE: the simulator's true altitude (m above sea level) and NED yaw (rad)."""
        self.ground = altitude if self.ground is None else self.ground
        self.true_height = altitude - self.ground
        self.true_yaw = yaw

    def write(self) -> None:
        if self.yaw is None or (self.reference is not None and self.true_ned is None):
            return
        position, heading = self.world_pose()
        pose = {"t": time.time(), "position": position, "heading": heading, "mode": self.mode, "armed": self.armed}
        if self.true_ned is not None:
            # The autopilot's own estimate beside the truth, for how far it is off.
            pose["estimate"] = self.in_world(self.ned)
            pose["estimate_velocity"] = world_vector(self.ned_velocity)
        if self.true_yaw is not None and self.true_tilt is not None and self.tilt is not None:
            # The estimated attitude beside the true one: roll and pitch (rad, NED body frame),
            # and the heading in the world frame.
            pose["tilt"], pose["estimate_tilt"] = list(self.true_tilt), list(self.tilt)
            pose["estimate_heading"] = world_heading(self.yaw)
        self.out.write(json.dumps(pose) + "\n")

    def see(self) -> None:
        if self.ned is None or self.yaw is None:
            return
        position, heading = self.world_pose()
        state = UavState(position, heading, self.target)
        t_us = int(time.monotonic() * 1e6)
        cell = self.model.target_image_cell(state)
        if cell is not None:
            ax, ay = self.model.image_cell_angles(cell)
            self.link.mav.landing_target_send(t_us, SEARCH_TARGET_NUM, MAV.MAV_FRAME_BODY_FRD, ax, ay, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], MAV.LANDING_TARGET_TYPE_VISION_OTHER, 0)
        tag = self.model.visible_tag(state)
        if tag is not None:
            cx, cy, cz = self.model.tag_center(tag)
            dx, dy, dz = cx - position[0], cy - position[1], cz - position[2]
            ahead = math.cos(heading) * dx + math.sin(heading) * dy
            left = -math.sin(heading) * dx + math.cos(heading) * dy
            self.link.mav.landing_target_send(t_us, tag, MAV.MAV_FRAME_BODY_FRD, 0.0, 0.0, math.sqrt(dx * dx + dy * dy + dz * dz), 0.0, 0.0, ahead, -left, -dz, [1.0, 0.0, 0.0, 0.0], MAV.LANDING_TARGET_TYPE_VISION_FIDUCIAL, 1)

    def run(self) -> None:
        next_frame = time.monotonic()
        next_heartbeat = next_frame
        while True:
            while (msg := self.link.recv_match(blocking=False)) is not None:
                self.absorb(msg)
            while self.truth is not None and (msg := self.truth.recv_match(blocking=False)) is not None:
                self.absorb_truth(msg)
            now = time.monotonic()
            if now >= next_heartbeat:
                # A heartbeat makes the autopilot route the other links' broadcasts here too.
                self.link.mav.heartbeat_send(MAV.MAV_TYPE_CAMERA, MAV.MAV_AUTOPILOT_INVALID, 0, 0, MAV.MAV_STATE_ACTIVE)
                next_heartbeat += 1.0
            if now >= next_frame:
                self.see()
                next_frame += 1.0 / CAMERA_RATE
            time.sleep(0.002)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--target", required=True)
    parser.add_argument("--origin", required=True, help="the world position of the autopilot's local NED origin")
    parser.add_argument("--connect", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--truth", help="the simulator's HIL_STATE_QUATERNION stream (PX4 SIH: udpin:127.0.0.1:19410), or `link` for an ArduPilot SITL's SIM_STATE on --connect")
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    Camera(args).run()


if __name__ == "__main__":
    main()
