"""The flight log (``mission.mcap``) and the live view: one set of Foxglove channels, fed by the
mission observer while the mission flies, written to MCAP and, with ``--live``, served to
Foxglove over WebSocket from the same foxglove-sdk context.

The MCAP writer finishes a chunk at the end of every action, so a crash or a cut link loses at
most the action in flight. docs/logs.md lists the channels.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm
from foxglove.websocket import ServerListener

from ubnav._core import Error, Scenario
from ubnav.logs.frames import BODY_FRAME, ESTIMATE_FRAME, WORLD_FRAME, log_origin_ns, stamp_ns, yaw_quaternion
from ubnav.report.data import Scene


class LogError(Error, ValueError):
    """A flight log or live view cannot be written or served; the message says why."""


MISSION_SCHEMA = {"title": "ubnav.Mission", "type": "object", "properties": {"state": {"type": "string"}, "scenario": {"type": "string"}, "solver": {"type": "string"}, "outcome": {"type": "string"}}}
ACTION_SCHEMA = {
    "title": "ubnav.Action",
    "type": "object",
    "properties": {"index": {"type": "integer"}, "action": {"type": ["integer", "null"]}, "action_name": {"type": "string"}, "predicted_pose": {"type": ["array", "null"]}, "planner": {"type": ["object", "null"]}},
}
STEP_SCHEMA = {"title": "ubnav.Step", "type": "object", "properties": {"index": {"type": "integer"}, "action_name": {"type": "string"}, "reward": {"type": "number"}, "observation": {"type": ["object", "null"]}, "update": {"type": ["object", "null"]}}}

SUBSCRIPTION_GRACE = 0.5  # s
# Messages queued per live client before the oldest are dropped: a lock-step mission streams a
# few thousand messages faster than a viewer may read them (the SDK's default is 1024).
LIVE_BACKLOG = 16384

GREY = fm.Color(r=0.55, g=0.55, b=0.6, a=0.6)
TALL = fm.Color(r=0.35, g=0.35, b=0.4, a=0.8)
TAG = fm.Color(r=0.1, g=0.6, b=0.9, a=1.0)
TARGET = fm.Color(r=0.9, g=0.15, b=0.1, a=1.0)
REGION = fm.Color(r=0.2, g=0.7, b=0.3, a=1.0)
FOOTPRINT = fm.Color(r=1.0, g=0.75, b=0.0, a=1.0)


def _json_schema(schema: dict) -> foxglove.Schema:
    """A named JSON schema (the SDK names an anonymous one by its hash)."""
    return foxglove.Schema(name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode())


def _json_channel(topic: str, schema: dict, context: foxglove.Context) -> foxglove.Channel:
    return foxglove.Channel(topic, schema=_json_schema(schema), message_encoding="json", context=context)


def _vector(p) -> fm.Vector3:
    return fm.Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _yaw(heading: float) -> fm.Quaternion:
    qx, qy, qz, qw = yaw_quaternion(heading)
    return fm.Quaternion(x=qx, y=qy, z=qz, w=qw)


def _pose(pose4) -> fm.Pose:
    return fm.Pose(position=_vector(pose4), orientation=_yaw(pose4[3]))


def _at(p) -> fm.Pose:
    return fm.Pose(position=_vector(p), orientation=fm.Quaternion(w=1.0))


def _timestamp(ns: int) -> fm.Timestamp:
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def _box_edges(lo, hi) -> list[fm.Point3]:
    """The 12 edges of an axis-aligned box as a line list (pairs of points)."""
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8) if sum(ca != cb for ca, cb in zip(corners[a], corners[b])) == 1]
    return [fm.Point3(x=corners[i][0], y=corners[i][1], z=corners[i][2]) for pair in pairs for i in pair]


def point_cloud(points, ns: int) -> fm.PointCloud:
    """x, y, z as little-endian float32, 12 bytes a point, in the world frame."""
    data = np.asarray(points, dtype="<f4").reshape(-1, 3).tobytes()
    fields = [fm.PackedElementField(name=n, offset=4 * i, type=fm.PackedElementFieldNumericType.Float32) for i, n in enumerate("xyz")]
    return fm.PointCloud(timestamp=_timestamp(ns), frame_id=WORLD_FRAME, pose=_at((0, 0, 0)), point_stride=12, fields=fields, data=data)


class MissionLog:
    """The mission observer (``observer(kind, payload_json)``) behind ``mission.mcap`` and the
    live view. Use as a context manager: the MCAP file is finished on exit, also after an error."""

    def __init__(self, scenario: Scenario, target, mcap_path: Path, *, live_port: int | None = None):
        self._scene = Scene.of(scenario)
        self._target = target
        self._context = foxglove.Context()
        self._subscribed = threading.Event()
        self._server = self._serve(live_port) if live_port is not None else None
        self._writer = self._open(mcap_path)
        ctx = self._context
        self._mission = _json_channel("/mission", MISSION_SCHEMA, ctx)
        self._scene_channel = fc.SceneUpdateChannel("/scene", context=ctx)
        self._tf = fc.FrameTransformsChannel("/tf", context=ctx)
        self._true_pose = fc.PoseInFrameChannel("/uav/pose/true", context=ctx)
        self._estimated_pose = fc.PoseInFrameChannel("/uav/pose/estimated", context=ctx)
        self._footprint = fc.SceneUpdateChannel("/camera/footprint", context=ctx)
        self._true_path = fc.PosesInFrameChannel("/trajectory/true", context=ctx)
        self._estimated_path = fc.PosesInFrameChannel("/trajectory/estimated", context=ctx)
        self._uav_particles = fc.PointCloudChannel("/belief/uav", context=ctx)
        self._target_particles = fc.PointCloudChannel("/belief/target", context=ctx)
        self._action = _json_channel("/planner/action", ACTION_SCHEMA, ctx)
        self._step = _json_channel("/planner/step", STEP_SCHEMA, ctx)
        self._events = fc.LogChannel("/events", context=ctx)
        self._origin = 0
        self._now = 0
        self._trajectory: dict[str, list] = {"true": [], "estimated": []}
        self._handlers = {
            "started": self._started,
            "sample": self._sample,
            "step_started": self._step_started,
            "step_ended": self._step_ended,
            "event": self._event,
            "world_changed": self._world_changed,
            "finished": self._finished,
        }

    # ------------------------------------------------------------------ set-up and tear-down

    def _serve(self, port: int):
        listener = _FirstSubscriber(self._subscribed)
        try:
            return foxglove.start_server(name="ubnav", host="127.0.0.1", port=port, context=self._context, server_listener=listener, message_backlog_size=LIVE_BACKLOG)
        except Exception as e:  # the SDK raises its own error types; all mean "cannot serve"
            raise LogError(f"cannot serve the live view on 127.0.0.1:{port}: {e}") from None

    def _open(self, path: Path):
        try:
            return foxglove.open_mcap(path, allow_overwrite=True, context=self._context)
        except Exception as e:
            if self._server is not None:
                self._server.stop()
            raise LogError(f"cannot write the flight log {path}: {e}") from None

    @property
    def live_url(self) -> str | None:
        return f"ws://127.0.0.1:{self._server.port}" if self._server is not None else None

    def wait_for_viewer(self) -> None:
        """Blocks until a live-view client subscribes to a channel (Ctrl-C gives up), then a
        moment more: a client subscribes channel by channel, and nothing is replayed to it."""
        try:
            while not self._subscribed.wait(0.2):
                pass
            time.sleep(SUBSCRIPTION_GRACE)
        except KeyboardInterrupt:
            raise LogError("interrupted while waiting for a Foxglove client") from None

    def close(self) -> None:
        self._writer.close()
        if self._server is not None:
            self._server.stop()
            self._server = None

    def __enter__(self) -> MissionLog:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    # ------------------------------------------------------------------ the observer

    def __call__(self, kind: str, payload: str) -> None:
        self._handlers[kind](json.loads(payload))

    def _ns(self, mission_time: float) -> int:
        return stamp_ns(self._origin, mission_time)

    def _started(self, p: dict) -> None:
        self._origin = log_origin_ns(p["clock"], p["takeoff_unix_ns"])
        self._now = self._origin
        # The wall clock stays out of the messages, so lock-step logs repeat exactly.
        set_up = {k: v for k, v in p.items() if k != "takeoff_unix_ns"}
        self._mission.log({"state": "started"} | set_up, log_time=self._now)
        # For tools that list a file's metadata (`mcap info`, Foxglove's data source info).
        self._writer.write_metadata("ubnav.mission", {k: v if isinstance(v, str) else json.dumps(v) for k, v in p.items()})
        self._log_scene()

    def _sample(self, p: dict) -> None:
        ns = self._now = self._ns(p["time"])
        stamp = _timestamp(ns)
        poses = {ESTIMATE_FRAME: p["estimated_pose"]}
        if p["true_pose"] is not None:
            poses[BODY_FRAME] = p["true_pose"]
            self._true_pose.log(fm.PoseInFrame(timestamp=stamp, frame_id=WORLD_FRAME, pose=_pose(p["true_pose"])), log_time=ns)
            self._trajectory["true"].append(p["true_pose"])
        self._estimated_pose.log(fm.PoseInFrame(timestamp=stamp, frame_id=WORLD_FRAME, pose=_pose(p["estimated_pose"])), log_time=ns)
        self._trajectory["estimated"].append(p["estimated_pose"])
        transforms = [fm.FrameTransform(timestamp=stamp, parent_frame_id=WORLD_FRAME, child_frame_id=child, translation=_vector(q), rotation=_yaw(q[3])) for child, q in poses.items()]
        self._tf.log(fm.FrameTransforms(transforms=transforms), log_time=ns)
        floor = self._scene.region_min[2] + 0.005
        corners = [fm.Point3(x=c[0], y=c[1], z=floor) for c in p["footprint"]]
        line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineLoop, pose=_at((0, 0, 0)), thickness=0.03, points=corners, color=FOOTPRINT)
        self._footprint.log(fm.SceneUpdate(entities=[fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="camera_footprint", lines=[line])]), log_time=ns)

    def _step_started(self, p: dict) -> None:
        ns = self._now = self._ns(p["time"])
        # The static scene again with every action, for live viewers who joined late.
        self._log_scene()
        belief = p.pop("belief")
        self._uav_particles.log(point_cloud(belief["uav"], ns), log_time=ns)
        self._target_particles.log(point_cloud(belief["target"], ns), log_time=ns)
        self._action.log(p | {"particles": belief["particles"]}, log_time=ns)

    def _step_ended(self, p: dict) -> None:
        step = {k: v for k, v in p["step"].items() if k != "belief"}
        self._step.log(step, log_time=self._now)
        self._log_trajectory()
        self._writer.flush()

    def _event(self, p: dict) -> None:
        ns = self._ns(p["time"])
        e = p["event"]
        # Scheduled changes are expected; every other event (fallbacks, late plans, failsafes,
        # a failing log) is worth a look.
        level = fm.LogLevel.Info if e["kind"] == "environment_change" else fm.LogLevel.Warning
        self._events.log(fm.Log(timestamp=_timestamp(ns), level=level, name=e["kind"], message=e["detail"]), log_time=ns)

    def _world_changed(self, p: dict) -> None:
        self._scene = Scene.of(self._scene.scenario, p["world"])
        self._log_scene()

    def _finished(self, record: dict) -> None:
        self._log_trajectory()
        summary = {k: record[k] for k in ("scenario", "solver", "seed", "outcome", "flight_time", "steps", "discounted_return", "tag_fixes")}
        self._mission.log({"state": "finished"} | summary, log_time=self._now)
        self._writer.flush()

    # ------------------------------------------------------------------ messages

    def _log_trajectory(self) -> None:
        stamp = _timestamp(self._now)
        for which, channel in (("true", self._true_path), ("estimated", self._estimated_path)):
            if self._trajectory[which]:
                channel.log(fm.PosesInFrame(timestamp=stamp, frame_id=WORLD_FRAME, poses=[_pose(q) for q in self._trajectory[which]]), log_time=self._now)

    def _log_scene(self) -> None:
        stamp = _timestamp(self._now)
        s = self._scene
        entities = [fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="region", lines=[fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, pose=_at((0, 0, 0)), thickness=0.02, points=_box_edges(s.region_min, s.region_max), color=REGION)])]
        for o in s.obstacles:
            centre = [(a + b) / 2 for a, b in zip(o.min, o.max)]
            size = [b - a for a, b in zip(o.min, o.max)]
            cube = fm.CubePrimitive(pose=_at(centre), size=_vector(size), color=TALL if s.is_tall(o) else GREY)
            entities.append(fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id=f"obstacle/{o.name}", cubes=[cube]))
        for t in s.tags:
            # A thin plate on the obstacle's face, labelled with the tag's id.
            nx, ny = t.normal
            plate = fm.CubePrimitive(pose=_at(t.center), size=_vector((0.02 if nx else 0.3, 0.02 if ny else 0.3, 0.3)), color=TAG)
            label = fm.TextPrimitive(pose=_at((t.center[0] + 0.1 * nx, t.center[1] + 0.1 * ny, t.center[2] + 0.25)), billboard=True, font_size=14, scale_invariant=True, color=TAG, text=f"tag {t.id}")
            entities.append(fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id=f"tag/{t.id}", cubes=[plate], texts=[label]))
        if self._target is not None:
            sphere = fm.SpherePrimitive(pose=_at(self._target), size=_vector((0.25, 0.25, 0.25)), color=TARGET)
            entities.append(fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="target", spheres=[sphere]))
        # Deletions apply first: obstacles an environment change removed disappear.
        clear = fm.SceneEntityDeletion(timestamp=stamp, type=fm.SceneEntityDeletionType.All)
        self._scene_channel.log(fm.SceneUpdate(deletions=[clear], entities=entities), log_time=self._now)


class _FirstSubscriber(ServerListener):
    """A WebSocket server listener that notes the first subscription of any client."""

    def __init__(self, event: threading.Event):
        self._event = event

    def on_subscribe(self, _client, _channel) -> None:
        self._event.set()
