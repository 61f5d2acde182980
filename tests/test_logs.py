"""Flight logs and the live view (docs/logs.md): mission.mcap read back with the `mcap` package,
the ROS 2 bag with `rosbags`, the live view with a plain WebSocket client, and bad input."""

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from websockets.sync.client import connect

import ubnav
from ubnav import _core

FOXGLOVE_SCHEMAS = {
    "/scene": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransforms",
    "/uav/pose/true": "foxglove.PoseInFrame",
    "/uav/pose/estimated": "foxglove.PoseInFrame",
    "/camera/footprint": "foxglove.SceneUpdate",
    "/trajectory/true": "foxglove.PosesInFrame",
    "/trajectory/estimated": "foxglove.PosesInFrame",
    "/belief/uav": "foxglove.PointCloud",
    "/belief/target": "foxglove.PointCloud",
    "/events": "foxglove.Log",
    "/mission": "ubnav.Mission",
    "/planner/action": "ubnav.Action",
    "/planner/step": "ubnav.Step",
}
TARGET = "5,6,0.15"


def ubnav_cli(*args: str, timeout: int = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=timeout)


def scenario_file(directory: Path, hover_time: float = 5.0) -> Path:
    """The five-obstacle scenario with the given take-off hover, new information on the target
    after 2 s of flight and an obstacle gone after 4 s (events in the logs)."""
    text = ubnav.load_scenario("paper-five-obstacles").to_toml().replace("hover_time = 5.0", f"hover_time = {hover_time}")
    text += '\n[[changes]]\ntime = 2.0\nkind = "target_prior"\nmean = [5.0, 6.0, 0.15]\n'
    text += '\n[[changes]]\ntime = 4.0\nkind = "remove_obstacle"\nname = "A-low"\n'
    path = directory / "scenario.toml"
    path.write_text(text)
    return path


def fly(out: Path, *extra: str) -> dict:
    result = ubnav_cli("run", str(scenario_file(out.parent)), "--target", TARGET, "--simulations", "300", "--seed", "2", "--out", str(out), "--no-report", *extra)
    assert result.returncode == 0, result.stderr
    return json.loads((out / "mission.json").read_text())


@pytest.fixture(scope="module")
def mission(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("logs") / "mission"
    return out, fly(out)


def mcap_messages(path: Path) -> dict[str, list]:
    """topic → [(log time, decoded message)], decoding protobuf with the schemas in the file."""
    by_topic: dict[str, list] = {}
    protobuf = DecoderFactory()
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema.name == FOXGLOVE_SCHEMAS[channel.topic]
            decode = json.loads if channel.message_encoding == "json" else protobuf.decoder_for(channel.message_encoding, schema)
            by_topic.setdefault(channel.topic, []).append((message.log_time, decode(message.data)))
    return by_topic


def lockstep_ns(t: float) -> int:
    """Lock-step logs are stamped from 0 in mission time (s since take-off)."""
    return round(t * 1e9)


def test_mcap_log_holds_the_mission_record(mission):
    out, record = mission
    log = mcap_messages(out / "mission.mcap")
    assert set(log) == set(FOXGLOVE_SCHEMAS)
    traj = record["trajectory"]
    poses = log["/uav/pose/true"]
    assert [t for t, _ in poses] == [lockstep_ns(t) for t in traj["time"]]
    for (_, m), p in zip(poses, traj["true_pose"]):
        assert m.frame_id == "world"
        assert [m.pose.position.x, m.pose.position.y, m.pose.position.z] == p[:3]
    clouds = log["/belief/uav"]
    starts = [lockstep_ns(record["flight_start"] + s["time"]) for s in record["records"]]
    assert [t for t, _ in clouds] == starts
    assert [len(m.data) // m.point_stride for _, m in clouds] == [len(s["belief"]["uav"]) for s in record["records"]]
    assert [f.name for f in clouds[0][1].fields] == ["x", "y", "z"]
    actions = [m["action_name"] for _, m in log["/planner/action"]]
    assert actions == [s["action_name"] for s in record["records"]]
    assert all(m["planner"]["simulations"] > 0 for _, m in log["/planner/action"] if m["action"] is not None)
    assert [m["reward"] for _, m in log["/planner/step"]] == [s["reward"] for s in record["records"]]
    # The scene: region, obstacles, the true target, then the obstacles the change left.
    scenes = [{e.id for e in m.entities} for _, m in log["/scene"]]
    assert {"region", "target", "obstacle/A-low"} <= scenes[0] and sum(i.startswith("obstacle/") for i in scenes[0]) == 5
    assert "obstacle/A-low" not in scenes[-1] and sum(i.startswith("obstacle/") for i in scenes[-1]) == 4
    assert all(m.deletions[0].type == 1 for _, m in log["/scene"])  # replace the whole scene
    footprint = log["/camera/footprint"][-1][1].entities[0].lines[0]
    assert len(footprint.points) == 4 and all(p.z < 0.05 for p in footprint.points)
    assert [m.name for _, m in log["/events"]] == [e["kind"] for e in record["events"]] == ["environment_change"] * 2
    assert log["/mission"][-1][1]["outcome"] == record["outcome"]
    transforms = log["/tf"][0][1].transforms
    assert {t.child_frame_id for t in transforms} == {"base_link", "base_link_estimated"}
    times = [t for messages in log.values() for t, _ in messages]
    assert min(times) >= 0
    with (out / "mission.mcap").open("rb") as f:
        metadata = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert metadata["ubnav.mission"]["clock"] == "lockstep" and metadata["ubnav.mission"]["seed"] == "2"


def test_lockstep_logs_are_identical_for_the_same_seed(mission, tmp_path: Path):
    out, _ = mission
    fly(tmp_path / "again")

    def stream(path: Path) -> list:
        with path.open("rb") as f:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(log_time_order=False)]

    assert stream(out / "mission.mcap") == stream(tmp_path / "again" / "mission.mcap")


def test_rosbag2_export_reads_back_with_rosbags(mission, tmp_path: Path):
    out, record = mission
    result = ubnav_cli("export", "--rosbag2", str(out), "--out", str(tmp_path / "bag"))
    assert result.returncode == 0, result.stderr
    by_topic: dict[str, list] = {}
    with AnyReader([tmp_path / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, stamp, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append((stamp, reader.deserialize(raw, connection.msgtype)))
    assert types["/ubnav/pose/true"] == "geometry_msgs/msg/PoseStamped"
    assert types["/ubnav/path/true"] == "nav_msgs/msg/Path"
    assert types["/ubnav/belief/uav"] == "sensor_msgs/msg/PointCloud2"
    assert types["/ubnav/action"] == "std_msgs/msg/String"
    for topic, which in (("/ubnav/pose/true", "true_pose"), ("/ubnav/pose/estimated", "estimated_pose")):
        positions = [(m.pose.position.x, m.pose.position.y, m.pose.position.z) for _, m in by_topic[topic]]
        assert positions == [tuple(p[:3]) for p in record["trajectory"][which]]
        stamps = [s for s, _ in by_topic[topic]]
        assert stamps == sorted(set(stamps))
        assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in by_topic[topic]] == stamps
        assert by_topic[topic][0][1].header.frame_id == "world"
    clouds = by_topic["/ubnav/belief/target"]
    assert [m.width for _, m in clouds] == [len(s["belief"]["target"]) for s in record["records"]]
    first = clouds[0][1]
    assert [f.name for f in first.fields] == ["x", "y", "z"] and first.point_step == 12
    xyz = struct.unpack_from("<3f", bytes(first.data))
    assert xyz == pytest.approx(record["records"][0]["belief"]["target"][0], abs=1e-6)
    path = by_topic["/ubnav/path/estimated"][-1][1]
    assert len(path.poses) == len(record["trajectory"]["time"])
    assert [json.loads(m.data)["kind"] for _, m in by_topic["/ubnav/events"]] == ["environment_change"] * 2
    assert {t.child_frame_id for t in by_topic["/tf"][0][1].transforms} == {"base_link", "base_link_estimated"}


def test_a_mission_without_ground_truth_exports_its_estimate(mission, tmp_path: Path):
    """A real vehicle has no true pose: the bag holds the estimate only."""
    _, record = mission
    record = record | {"trajectory": record["trajectory"] | {"true_pose": []}}
    (tmp_path / "flight").mkdir()
    (tmp_path / "flight" / "mission.json").write_text(json.dumps(record))
    result = ubnav_cli("export", "--rosbag2", str(tmp_path / "flight"))
    assert result.returncode == 0, result.stderr
    with AnyReader([tmp_path / "flight" / "mission.rosbag2"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        frames = {t.child_frame_id for c, _, raw in reader.messages() if c.topic == "/tf" for t in reader.deserialize(raw, c.msgtype).transforms}
    assert counts["/ubnav/pose/true"] == counts["/ubnav/path/true"] == 0
    assert counts["/ubnav/pose/estimated"] == len(record["trajectory"]["time"])
    assert frames == {"base_link_estimated"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_live_view_serves_the_log_channels(tmp_path: Path):
    port = free_port()
    args = ["run", str(scenario_file(tmp_path)), "--target", TARGET, "--simulations", "200", "--live", "--live-port", str(port), "--out", str(tmp_path / "live"), "--no-report"]
    process = subprocess.Popen([sys.executable, "-m", "ubnav", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        received = watch_live_view(port)
        assert process.wait(timeout=60) == 0, process.stderr.read()
    finally:
        process.kill()
    advertised, counts = received
    assert advertised == set(FOXGLOVE_SCHEMAS)
    record = json.loads((tmp_path / "live" / "mission.json").read_text())
    assert counts["/uav/pose/true"] == len(record["trajectory"]["time"])
    assert counts["/belief/uav"] == counts["/planner/action"] == record["steps"]
    assert counts["/scene"] == record["steps"] + 1 + 2  # take-off, each action, each change


def test_ctrl_c_while_waiting_for_a_viewer_ends_cleanly(tmp_path: Path):
    port = free_port()
    args = ["run", "paper-five-obstacles", "--simulations", "10", "--live", "--live-port", str(port), "--out", str(tmp_path), "--no-report"]
    process = subprocess.Popen([sys.executable, "-m", "ubnav", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with live_client(port):
            pass
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == 2 and "waiting for a Foxglove client" in stderr and "Traceback" not in stderr, stderr
    assert not (tmp_path / "mission.json").exists()


def live_client(port: int):
    """A Foxglove WebSocket client connection, once the server is up."""
    deadline = time.monotonic() + 30
    while True:
        try:
            return connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], open_timeout=2)
        except OSError:
            assert time.monotonic() < deadline, "the live view never came up"
            time.sleep(0.1)


def watch_live_view(port: int) -> tuple[set[str], dict[str, int]]:
    """Connects as a Foxglove client, subscribes to every advertised channel and counts the
    messages until the server closes."""
    ws = live_client(port)
    topics: dict[int, str] = {}
    counts: dict[str, int] = {}
    with ws:
        for frame in ws:
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "advertise":
                    new = {c["id"]: c["topic"] for c in message["channels"]}
                    topics |= new
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": cid, "channelId": cid} for cid in new]}))
            elif frame[0] == 1:  # message data: opcode, subscription id, log time, payload
                _, subscription, _ = struct.unpack_from("<BIQ", frame)
                counts[topics[subscription]] = counts.get(topics[subscription], 0) + 1
    return set(topics.values()), counts


def test_a_killed_mission_leaves_a_readable_log(tmp_path: Path):
    """The log is streamed: after the first actions, a killed process leaves every finished
    action in mission.mcap (no footer, so read as a stream)."""
    scenario = scenario_file(tmp_path, hover_time=0.5)
    out = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "ubnav", "run", str(scenario), "--target", TARGET, "--simulations", "200", "--realtime", "--out", str(out), "--no-report"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while len(streamed_topics(out / "mission.mcap").get("/planner/step", [])) < 2:
            assert process.poll() is None and time.monotonic() < deadline, "the mission ended before two actions were logged"
            time.sleep(0.2)
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        process.kill()
    assert not (out / "mission.json").exists()
    topics = streamed_topics(out / "mission.mcap")
    assert len(topics["/planner/step"]) >= 2 and len(topics["/uav/pose/true"]) >= 10
    # Real time: stamped from the wall clock at take-off.
    assert abs(topics["/mission"][0] - time.time_ns()) < 60e9


def streamed_topics(path: Path) -> dict[str, list[int]]:
    """topic → log times of the messages readable so far from a log that may be unfinished:
    its last chunk is still open (its length not yet written) or cut short."""
    channels: dict[int, str] = {}
    found: dict[str, list[int]] = {}
    if not path.exists():
        return found
    try:
        with path.open("rb") as f:
            for r in StreamReader(f, skip_magic=False).records:
                if isinstance(r, Channel):
                    channels[r.id] = r.topic
                elif isinstance(r, Message):
                    found.setdefault(channels[r.channel_id], []).append(r.log_time)
    except (EndOfFile, RecordLengthLimitExceeded):
        pass
    return found


def test_eval_keeps_the_flight_log_of_the_runs_it_keeps_in_full(tmp_path: Path):
    result = ubnav_cli("eval", "paper-five-obstacles", "--targets", "5,1,0.15", "--runs", "2", "--simulations", "200", "--out", str(tmp_path), "--no-report")
    assert result.returncode == 0, result.stderr
    runs = tmp_path / "runs"
    assert sorted(p.name for p in runs.glob("*.mcap")) == ["pomcp-target0-run000.mission.mcap"]
    assert "/belief/uav" in mcap_messages(runs / "pomcp-target0-run000.mission.mcap")
    result = ubnav_cli("export", "--rosbag2", str(runs / "pomcp-target0-run000.mission.json"))
    assert result.returncode == 0 and (runs / "pomcp-target0-run000.mission.rosbag2" / "metadata.yaml").is_file(), result.stderr


def test_a_failing_observer_is_recorded_and_ctrl_c_aborts_the_mission_keeping_its_record():
    scenario = ubnav.load_scenario("paper-five-obstacles")

    def failing(kind: str, payload: str) -> None:
        if kind == "sample":
            raise OSError("disk full")

    record = json.loads(_core.simulate_mission(scenario, (5.0, 1.0, 0.15), simulations=100, observer=failing))
    errors = [e for e in record["events"] if e["kind"] == "observer_error"]
    assert len(errors) == 1 and "OSError: disk full" in errors[0]["detail"] and "sample" in errors[0]["detail"]
    seen = []

    def interrupted(kind: str, payload: str) -> None:
        seen.append(kind)
        if kind == "step_started":
            raise KeyboardInterrupt

    # Ctrl-C in the observer lands and ends the mission as aborted; the record is kept.
    record = json.loads(_core.simulate_mission(scenario, (5.0, 1.0, 0.15), simulations=100, observer=interrupted))
    assert record["outcome"] == "aborted" and record["steps"] == 1
    assert seen[-1] == "finished"


def test_bad_input_gets_a_clear_error(tmp_path: Path, mission):
    out, _ = mission
    cases = [
        (["export", "--rosbag2", str(tmp_path)], "holds no mission.json"),
        (["export", "--rosbag2", str(out), "--out", str(tmp_path)], "exists already"),
    ]
    (tmp_path / "file").write_text("")
    cases.append((["export", "--rosbag2", str(out), "--out", str(tmp_path / "file" / "bag")], "cannot write the bag"))
    for args, expected in cases:
        result = ubnav_cli(*args)
        assert result.returncode == 2 and expected in " ".join(result.stderr.split()) and "Traceback" not in result.stderr, (args, result.stderr)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = ubnav_cli("run", "paper-five-obstacles", "--simulations", "10", "--live", "--live-port", str(port), "--out", str(tmp_path / "live"), "--no-report")
    assert result.returncode == 2 and f"127.0.0.1:{port}" in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_records_are_checked_against_the_schema_the_core_generates(mission):
    # The check reads the core's schema of its record types, not a description kept by hand:
    # a flown record passes it whole, and every key the record has is one the schema requires.
    from ubnav.logs.record import check_mission_record, mission_record_schema

    out, record = mission
    assert check_mission_record(record, out / "mission.json") is record
    schema = mission_record_schema()
    assert schema == json.loads(_core.mission_record_schema())
    # scenario_toml is the one key a record may lack (records written before it was kept).
    assert "scenario_toml" in schema["properties"]
    assert sorted(schema["required"] + ["scenario_toml"]) == sorted(record)
    assert sorted(schema["$defs"]["StepRecord"]["required"]) == sorted(record["records"][0])
