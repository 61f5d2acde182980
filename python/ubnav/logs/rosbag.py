"""``ubnav export --rosbag2``: a mission record (``mission.json``) as a ROS 2 bag, so ROS 2 users
can replay a mission with ``ros2 bag play`` and look at it in RViz. The topics are listed in
docs/logs.md; frames and stamps are the flight log's (:mod:`ubnav.logs.frames`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

from ubnav.files import read_json
from ubnav.logs.frames import BODY_FRAME, ESTIMATE_FRAME, WORLD_FRAME, record_origin_ns, stamp_ns, yaw_quaternion
from ubnav.logs.mission_log import LogError
from ubnav.logs.record import check_mission_record

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types

TOPICS = {
    "/ubnav/pose/true": "geometry_msgs/msg/PoseStamped",
    "/ubnav/pose/estimated": "geometry_msgs/msg/PoseStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/ubnav/path/true": "nav_msgs/msg/Path",
    "/ubnav/path/estimated": "nav_msgs/msg/Path",
    "/ubnav/belief/uav": "sensor_msgs/msg/PointCloud2",
    "/ubnav/belief/target": "sensor_msgs/msg/PointCloud2",
    "/ubnav/action": "std_msgs/msg/String",
    "/ubnav/step": "std_msgs/msg/String",
    "/ubnav/events": "std_msgs/msg/String",
}


def _header(ns: int, frame: str = WORLD_FRAME):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame)


def _ros_pose(pose4):
    x, y, z, w = yaw_quaternion(pose4[3])
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=pose4[0], y=pose4[1], z=pose4[2]), orientation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))


def _pose_stamped(ns: int, pose4):
    return T["geometry_msgs/msg/PoseStamped"](header=_header(ns), pose=_ros_pose(pose4))


def _transform(ns: int, child: str, pose4):
    x, y, z, w = yaw_quaternion(pose4[3])
    tf = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=pose4[0], y=pose4[1], z=pose4[2]), rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))
    return T["geometry_msgs/msg/TransformStamped"](header=_header(ns), child_frame_id=child, transform=tf)


def _point_cloud(ns: int, points):
    """An unorganised cloud (height 1) of x, y, z float32 fields, little-endian."""
    data = np.asarray(points, dtype="<f4").reshape(-1, 3)
    field = T["sensor_msgs/msg/PointField"]
    fields = [field(name=n, offset=4 * i, datatype=field.FLOAT32, count=1) for i, n in enumerate("xyz")]
    return T["sensor_msgs/msg/PointCloud2"](
        header=_header(ns), height=1, width=len(data), fields=fields, is_bigendian=False, point_step=12, row_step=12 * len(data), data=np.frombuffer(data.tobytes(), dtype=np.uint8), is_dense=True
    )


def _path(ns: int, times: list[float], poses: list, until: float):
    """The path flown up to mission time ``until``, each pose stamped with its sample's time."""
    return T["nav_msgs/msg/Path"](header=_header(ns), poses=[_pose_stamped(ns, p) for t, p in zip(times, poses) if t <= until + 1e-9])


def _string(payload: dict):
    return T["std_msgs/msg/String"](data=json.dumps(payload))


def bag_messages(record: dict) -> list[tuple[int, str, object]]:
    """Every message of the bag as (stamp ns, topic, message), in time order."""
    origin = record_origin_ns(record)
    traj = record["trajectory"]
    times, true, estimated = traj["time"], traj["true_pose"], traj["estimated_pose"]
    messages = []
    for i, t in enumerate(times):
        ns = stamp_ns(origin, t)
        transforms = [_transform(ns, ESTIMATE_FRAME, estimated[i])]
        messages.append((ns, "/ubnav/pose/estimated", _pose_stamped(ns, estimated[i])))
        if i < len(true):
            transforms.append(_transform(ns, BODY_FRAME, true[i]))
            messages.append((ns, "/ubnav/pose/true", _pose_stamped(ns, true[i])))
        messages.append((ns, "/tf", T["tf2_msgs/msg/TFMessage"](transforms=transforms)))
    start = record["flight_start"]
    steps = record["records"]
    ends = [s["time"] for s in steps[1:]] + [record["flight_time"]]
    for step, end in zip(steps, ends):
        ns, end_ns = stamp_ns(origin, start + step["time"]), stamp_ns(origin, start + end)
        messages.append((ns, "/ubnav/belief/uav", _point_cloud(ns, step["belief"]["uav"])))
        messages.append((ns, "/ubnav/belief/target", _point_cloud(ns, step["belief"]["target"])))
        action = {k: step[k] for k in ("index", "action", "action_name", "predicted_pose", "planner")} | {"particles": step["belief"]["particles"]}
        messages.append((ns, "/ubnav/action", _string(action)))
        messages.append((end_ns, "/ubnav/step", _string({k: v for k, v in step.items() if k != "belief"})))
        messages.append((end_ns, "/ubnav/path/estimated", _path(end_ns, times, estimated, start + end)))
        if true:
            messages.append((end_ns, "/ubnav/path/true", _path(end_ns, times, true, start + end)))
    for e in record["events"]:
        messages.append((stamp_ns(origin, start + e["time"]), "/ubnav/events", _string(e)))
    return sorted(messages, key=lambda m: m[0])


def record_path(mission: Path) -> Path:
    """The record of a mission directory, or a record file itself (an evaluation's
    ``runs/*.mission.json``)."""
    return mission if mission.is_file() else mission / "mission.json"


def read_record(path: Path) -> dict:
    if not path.is_file():
        raise LogError(f"{path.parent} holds no mission.json (give the directory `ubnav run` or `ubnav demo` wrote, or a mission record)")
    return check_mission_record(read_json(path, "mission record", LogError), path, LogError)


def export_rosbag2(mission: Path, out: Path | None = None) -> Path:
    """Writes the bag of a mission directory's ``mission.json`` (or of a record file) to
    ``out``, by default beside the record (``mission.rosbag2``); ``out`` must not exist yet.
    Returns ``out``."""
    path = record_path(mission)
    record = read_record(path)
    out = out if out is not None else path.with_suffix(".rosbag2")
    if out.exists():
        raise LogError(f"{out} exists already; remove it or choose another --out")
    messages = bag_messages(record)
    try:
        with Writer(out, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
            connections = {topic: writer.add_connection(topic, msgtype, typestore=TYPESTORE) for topic, msgtype in TOPICS.items()}
            for ns, topic, msg in messages:
                writer.write(connections[topic], ns, TYPESTORE.serialize_cdr(msg, TOPICS[topic]))
    except (OSError, WriterError) as e:
        raise LogError(f"cannot write the bag to {out}: {getattr(e, 'strerror', None) or e}") from None
    return out
