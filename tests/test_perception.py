"""ubnav.perception: frames, calibration files, detection on rendered images of known poses,
the seam into the mission runtime, image sources and the command line."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

import ubnav
import ubnav.cli
import ubnav.missions
from ubnav.perception import Calibration, CalibrationError, ImageError, RenderedCameras, RosBagSource, ScenarioPerception, calibrate, load_calibration, write_image_bag
from ubnav.perception.cameras import read
from ubnav.perception.frames import Mounting, camera_to_world, face_marker_rotation, pose_of_camera, world_to_camera
from ubnav.perception.render import Degradation, RenderedCamera

FOUR = "paper-four-obstacles-tags"
T1 = np.array([3.0, 1.9, 0.8])  # the tag of T1-ahead, on its -y face
TARGET = (2.65, -2.33, 0.15)


FOUR_TOML = (Path(__file__).parents[1] / "scenarios" / f"{FOUR}.toml").read_text()


def scenario(extra: str = "", start: str | None = None) -> ubnav.Scenario:
    """The four-obstacle scenario with ``extra`` tables laid over it (and another ``start``)."""
    text = FOUR_TOML if start is None else FOUR_TOML.replace("start = [3.0, 0.55, 0.7]", f"start = {start}", 1)
    return ubnav.Scenario.from_toml(text + "\n" + extra, "test")


def distorted(width=640, height=360) -> Calibration:
    """A lens with barrel distortion, square pixels and the front camera's 80° across."""
    ideal = Calibration.ideal(width, height, math.tan(math.radians(40)), math.tan(math.radians(40)) * height / width)
    return Calibration(ideal.matrix, np.array([-0.12, 0.03, 0.0005, -0.0003, 0.0]), width, height)


# --- frames -------------------------------------------------------------------------------


def test_mountings_point_the_cameras_where_the_paper_has_them():
    front = Mounting.front((0.15, 0.0, 0.0), pitch_deg=10.0)
    # The optical axis (camera z) is the body's forward axis pitched 10° down; image right is
    # the body's right (-left), image down the body's down.
    assert np.allclose(front.rotation[:, 2], [math.cos(math.radians(10)), 0.0, -math.sin(math.radians(10))])
    assert np.allclose(Mounting.front().rotation @ [1.0, 0, 0], [0, -1, 0])
    assert np.allclose(Mounting.front().rotation @ [0, 1.0, 0], [0, 0, -1])
    down = Mounting.down(pitch_deg=12.7)
    # Straight down turned 12.7° forward; the image's top edge ahead (image y is the body's back).
    assert np.allclose(down.rotation[:, 2], [math.sin(math.radians(12.7)), 0.0, -math.cos(math.radians(12.7))])
    assert np.allclose(Mounting.down().rotation @ [0, 1.0, 0], [-1, 0, 0])
    for m in (front, down, Mounting.front(yaw_deg=30, pitch_deg=-5)):
        assert np.allclose(m.rotation @ m.rotation.T, np.eye(3)) and np.isclose(np.linalg.det(m.rotation), 1.0)


def test_camera_poses_round_trip_to_the_vehicle_pose():
    pose = (1.0, -2.0, 0.7, math.radians(120))
    m = Mounting.front((0.15, 0.02, -0.03), yaw_deg=5, pitch_deg=8)
    r_wc, t_wc = camera_to_world(pose, m)
    # Heading 120°: the camera 0.15 m ahead along (cos 120°, sin 120°) plus the offsets.
    heading = pose[3]
    ahead = np.array([math.cos(heading), math.sin(heading), 0]) * 0.15 + np.array([-math.sin(heading), math.cos(heading), 0]) * 0.02 + [0, 0, -0.03]
    assert np.allclose(t_wc, np.array(pose[:3]) + ahead)
    r, t = world_to_camera(pose, m)
    assert np.allclose(r @ t_wc + t, 0) and np.allclose(r, r_wc.T)
    position, h = pose_of_camera(r_wc, t_wc, m)
    assert np.allclose(position, pose[:3]) and math.isclose(h, heading)
    # An upright tag on a -y face: x to +x, y up, z out of the face (-y).
    assert np.allclose(face_marker_rotation([0, -1, 0]), [[1, 0, 0], [0, 0, -1], [0, 1, 0]])


# --- calibration files --------------------------------------------------------------------


@pytest.mark.parametrize("form", ["opencv", "ros"])
def test_calibration_files_round_trip(tmp_path, form):
    c = distorted()
    path = tmp_path / f"cam-{form}.yaml"
    c.save(path, form)
    back = load_calibration(path)
    assert (back.width, back.height) == (640, 360)
    assert np.allclose(back.matrix, c.matrix) and np.allclose(back.distortion, c.distortion)
    if form == "opencv":
        assert path.read_text().startswith("%YAML")
    else:
        assert "distortion_model: plumb_bob" in path.read_text()


@pytest.mark.parametrize(
    "text, field",
    [
        ("image_width: 640\nimage_height: 360\ndistortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n", "camera_matrix is missing"),
        ("image_width: 640\nimage_height: 360\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180, 0, 0, 1]}\n", "distortion_coefficients is missing"),
        ("image_width: 640\nimage_height: 360\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180]}\ndistortion_coefficients: {data: [0, 0, 0, 0, 0]}\n", "camera_matrix must be 3 × 3"),
        ("image_width: 640\nimage_height: 360\ncamera_matrix: {rows: 3, cols: 3, data: [-5, 0, 320, 0, 500, 180, 0, 0, 1]}\ndistortion_coefficients: {data: [0, 0, 0, 0, 0]}\n", "fx, fy > 0"),
        ("image_width: 640\nimage_height: 360\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180, 0, 0, 1]}\ndistortion_coefficients: {data: [0, 0, x]}\n", "distortion_coefficients must hold a list of numbers"),
        ("image_width: -1\nimage_height: 360\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180, 0, 0, 1]}\ndistortion_coefficients: {data: [0, 0, 0, 0, 0]}\n", "image_width must be a whole number"),
        ("image_width: 640\nimage_height: 360\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180, 0, 0, 1]}\ndistortion_coefficients: {data: [0, 0, 0]}\n", "distortion_coefficients must hold 4, 5"),
        ("camera_matrix: [unclosed\n", "not YAML"),
        ("- just\n- a list\n", "not a calibration file"),
        ("%YAML:1.0\n---\nimage_width: 640\nimage_height: 360\n", "camera_matrix is missing"),
    ],
)
def test_bad_calibration_files_name_the_file_and_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError) as e:
        load_calibration(path)
    assert str(path) in str(e.value) and field in str(e.value)


def test_a_missing_calibration_file_and_a_bad_image_are_named(tmp_path):
    with pytest.raises(CalibrationError, match="nope.yaml: cannot be read"):
        load_calibration(tmp_path / "nope.yaml")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png")
    with pytest.raises(ImageError, match="junk.png: not an image"):
        calibrate([junk])


def _board_views(calibration: Calibration, n: int = 8):
    """A 9 × 6 chessboard (25 mm squares) seen from ``n`` poses through ``calibration``'s
    pinhole (no distortion): each view a homography of the board's image."""
    square_px = 40
    board = np.full((8 * square_px, 11 * square_px), 255, np.uint8)
    for i in range(7):
        for j in range(10):
            if (i + j) % 2 == 0:
                board[int((i + 0.5) * square_px) : int((i + 1.5) * square_px), int((j + 0.5) * square_px) : int((j + 1.5) * square_px)] = 0
    metres_per_px = 0.025 / square_px
    rng = np.random.default_rng(4)
    views = []
    for _ in range(n):
        rvec = rng.uniform(-0.35, 0.35, 3)
        r = cv2.Rodrigues(rvec)[0]
        t = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.45, 0.6)]) - r @ [0.1375, 0.1, 0]
        # Board pixel (u, v) is the point (u, v) · metres_per_px on the board's plane.
        h = calibration.matrix @ np.column_stack([r[:, 0] * metres_per_px, r[:, 1] * metres_per_px, t])
        views.append(cv2.warpPerspective(board, h / h[2, 2], (calibration.width, calibration.height), flags=cv2.INTER_LINEAR, borderValue=180))
    return views


def test_calibrate_measures_a_known_camera_from_chessboard_views(tmp_path):
    truth = Calibration.ideal(640, 480, 0.5, 0.375)
    paths = []
    for i, view in enumerate(_board_views(truth)):
        paths.append(tmp_path / f"view{i}.png")
        cv2.imwrite(str(paths[-1]), view)
    got, skipped = calibrate(paths, board="chessboard", columns=9, rows=6, square=0.025)
    assert not skipped
    assert got.rms < 0.5
    assert abs(got.matrix[0, 0] - truth.matrix[0, 0]) < 0.02 * truth.matrix[0, 0]
    assert abs(got.matrix[1, 1] - truth.matrix[1, 1]) < 0.02 * truth.matrix[1, 1]
    out = tmp_path / "measured.yaml"
    assert ubnav.cli.main(["calibrate", *map(str, paths), "--out", str(out)]) == 0
    assert np.allclose(load_calibration(out).matrix, got.matrix, rtol=1e-6)


# --- scenario keys ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "extra, field",
    [
        ('[perception]\ndictionary = "DICT_9X9_1"\n', "perception.dictionary"),
        ("[perception]\ntag_size = 0.0\n", "perception.tag_size"),
        ('[perception]\ndictionary = "DICT_APRILTAG_16h5"\n[perception.target]\nmarker_id = 40\n', "perception.target.marker_id"),
        ("[perception.target]\nmarker_id = 3\n", "perception.target.marker_id"),
        ("[perception.front_camera]\nresolution = [0, 480]\n", "perception.front_camera.resolution[0]"),
        ("[perception.down_camera]\nrate = 0.0\n", "perception.down_camera.rate"),
        ("[perception.down_camera]\npitch_deg = 95.0\n", "perception.down_camera.pitch_deg"),
        ("[perception.render]\nexposure = -1.0\n", "perception.render.exposure"),
        ('[sensors]\ncamera = "drawn"\n', "sensors.camera"),
    ],
)
def test_perception_keys_are_validated_naming_the_field(extra, field):
    with pytest.raises(ubnav.ScenarioError) as e:
        scenario(extra)
    assert field in str(e.value)


def test_a_tag_id_beyond_its_dictionary_is_an_error_naming_the_tag():
    text = FOUR_TOML.replace('center = [3.0, 1.9, 0.8] }', 'center = [3.0, 1.9, 0.8], dictionary = "DICT_APRILTAG_16h5", size = 0.1 }', 1)
    assert text != FOUR_TOML
    ubnav.Scenario.from_toml(text, "ok")
    with pytest.raises(ubnav.ScenarioError, match=r"obstacles\[0\]\.tags\[0\]\.size"):
        ubnav.Scenario.from_toml(text.replace("size = 0.1", "size = -0.1"), "bad")


def test_a_calibration_that_disagrees_with_the_fields_of_view_warns(tmp_path):
    path = tmp_path / "wide.yaml"
    Calibration.ideal(640, 360, 1.2, 0.675).save(path)
    with pytest.warns(UserWarning, match="horizontal_fov_deg is 80.0° but the calibration's is 100.4°"):
        ScenarioPerception(scenario(f'[perception.front_camera]\ncalibration = "{path}"\n'))
    distorted().save(path)
    assert ScenarioPerception(scenario(f'[perception.front_camera]\ncalibration = "{path}"\n')).warnings == []


def test_a_scenario_files_calibration_paths_are_taken_from_its_directory(tmp_path, monkeypatch):
    (tmp_path / "flight" / "cal").mkdir(parents=True)
    distorted().save(tmp_path / "flight" / "cal" / "front.yaml")
    room = tmp_path / "flight" / "room.toml"
    room.write_text(FOUR_TOML + '\n[perception.front_camera]\ncalibration = "cal/front.yaml"\n')
    monkeypatch.chdir(tmp_path)
    p = ScenarioPerception(ubnav.Scenario.load(room))
    assert np.allclose(p.front.calibration.distortion, distorted().distortion)
    (tmp_path / "flight" / "cal" / "front.yaml").unlink()
    with pytest.raises(ubnav.ScenarioError, match=r"room\.toml.*perception\.front_camera\.calibration.*no such file .*flight/cal/front\.yaml"):
        ubnav.Scenario.load(room)


# --- detection on known-pose renders --------------------------------------------------------


def _front_pose(distance: float, angle_deg: float, mount_ahead: float = 0.15):
    """The pose whose front camera is ``distance`` from T1's tag, ``angle_deg`` off its normal,
    looking at it."""
    a = math.radians(angle_deg)
    cam = T1 + distance * np.array([math.sin(a), -math.cos(a), 0.0])
    heading = math.atan2(T1[1] - cam[1], T1[0] - cam[0])
    body = cam - mount_ahead * np.array([math.cos(heading), math.sin(heading), 0.0])
    return (*body, heading)


def test_tags_rendered_at_known_poses_give_fixes_within_the_stated_errors(tmp_path):
    path = tmp_path / "front.yaml"
    distorted().save(path)
    # The range opened to 1.2 m, so that a tag 1 m away fixes the pose whatever the noise.
    p = ScenarioPerception(scenario(f'[perception.front_camera]\ncalibration = "{path}"\n[observation.front_camera]\nrange = 1.2\n'))
    cameras = RenderedCameras(p, TARGET, seed=5)
    front = cameras.cameras["front"][1]
    rng = np.random.default_rng(5)
    for angle in (0.0, 30.0):
        position, heading = [], []
        for _ in range(10):
            pose = _front_pose(1.0, angle)
            measured = pose[3] + math.radians(0.5) * rng.standard_normal()
            reading = read(p, "front", front.render(pose, rng), 0.0, measured)
            assert reading.fix is not None and reading.fix.tag == 1
            position.append(np.linalg.norm(reading.fix.position - pose[:3]))
            heading.append(abs(math.degrees(reading.fix.heading - pose[3])))
            assert math.isclose(reading.fix.distance, 1.0, abs_tol=0.02)
            assert math.isclose(math.degrees(reading.fix.viewing_angle), angle, abs_tol=4.0)
        # The errors at 1 m, as the mean over frames; no frame far off.
        assert np.mean(position) <= 0.02 and np.mean(heading) <= 2.0, (position, heading)
        assert max(position) <= 0.04 and max(heading) <= 4.0, (position, heading)
    # Beyond the front camera's range the tag is seen but gives no fix, as in the model.
    far = read(p, "front", front.render(_front_pose(1.5, 0.0), rng), 0.0, math.pi / 2)
    assert 1 in far.tags and far.fix is None


def test_the_uncertainty_of_a_fix_grows_with_distance_and_viewing_angle():
    p = ScenarioPerception(scenario())
    u = p.uncertainty
    assert math.isclose(u.at(1.0, 0.0)[0], 0.03) and math.isclose(math.degrees(u.at(1.0, 0.0)[1]), 1.0)
    assert math.isclose(u.at(2.0, 0.0)[0], 0.12) and math.isclose(u.at(2.0, 0.0)[1], 2 * u.at(1.0, 0.0)[1])
    assert math.isclose(u.at(1.0, math.radians(60))[0], 0.06)


def _pose_seeing_target_in(p: ScenarioPerception, model: ubnav.UavModel, cell, heading: float, height: float = 0.9):
    """The pose at ``height`` with ``heading`` whose downward camera sees the target in the
    centre of image ``cell`` (the model's camera angles of that cell)."""
    ax, ay = model.image_cell_angles(cell)
    r_wc, t_wc = camera_to_world((0.0, 0.0, height, heading), p.down.mounting)
    ray = r_wc @ np.array([math.tan(ax), math.tan(ay), 1.0])
    hit = t_wc + ray * (TARGET[2] - t_wc[2]) / ray[2]
    return (TARGET[0] - hit[0], TARGET[1] - hit[1], height, heading)


def test_the_target_rendered_below_is_found_in_the_paper_s_image_cell():
    p = ScenarioPerception(scenario())
    down = RenderedCameras(p, TARGET, seed=1).cameras["down"][1]
    model = ubnav.UavModel(scenario(), TARGET)
    rng = np.random.default_rng(1)
    for cell, heading, height in (((1, 1), math.pi / 2, 0.7), ((0, 1), math.pi / 2, 0.7), ((2, 0), math.pi / 2, 1.0), ((2, 1), 0.3, 1.0), ((1, 0), -2.0, 1.2)):
        pose = _pose_seeing_target_in(p, model, cell, heading, height)
        reading = read(p, "down", down.render(pose, rng), 0.0, pose[3], pose)
        assert reading.target is not None and tuple(reading.target.cell) == cell
        assert np.linalg.norm(reading.target.world - TARGET) < 0.02
    # Straight above, the target is in the middle column; the model's synthetic camera agrees.
    pose = _pose_seeing_target_in(p, model, (1, 1), math.pi / 2)
    assert model.target_image_cell(ubnav.UavState(pose[:3], pose[3], TARGET)) == (1, 1)
    # Far from the target nothing is found.
    assert read(p, "down", down.render((4.5, 5.0, 0.9, math.pi / 2), rng), 0.0, math.pi / 2, None).target is None


def test_a_colour_target_is_found_as_a_blob():
    sc = scenario('[perception.target]\nkind = "colour"\nsize = 0.25\n')
    p = ScenarioPerception(sc)
    down = RenderedCameras(p, TARGET, seed=2).cameras["down"][1]
    pose = _pose_seeing_target_in(p, ubnav.UavModel(sc, TARGET), (2, 0), math.pi / 2)
    reading = read(p, "down", down.render(pose, np.random.default_rng(2)), 0.0, pose[3], pose)
    assert tuple(reading.target.cell) == (2, 0)
    assert np.linalg.norm(reading.target.world - TARGET) < 0.03


def test_detection_fails_gracefully_when_the_image_is_ruined():
    p = ScenarioPerception(scenario())
    cal = p.front.calibration
    camera = RenderedCamera(p.scene(TARGET), cal, p.front.mounting, Degradation(noise_sd=2.0, blur_sd=12.0))
    reading = read(p, "front", camera.render(_front_pose(0.8, 0.0), np.random.default_rng(0)), 0.0, math.pi / 2)
    assert reading.fix is None and reading.tags == []


# --- the mission seam, replay, command line -------------------------------------------------


def test_a_mission_flies_with_perception_in_the_loop():
    # Taking off 0.75 m in front of T1's tag (its camera 0.75 m away): it fixes the pose while it hovers.
    sc = scenario('[sensors]\ncamera = "rendered"\n', start="[3.0, 1.0, 0.8]")
    cameras = RenderedCameras(ScenarioPerception(sc), TARGET, seed=3)
    record = ubnav.missions.run_mission(sc, TARGET, simulations=300, seed=3, camera=cameras)
    assert record["outcome"] == "detected", record["outcome"]
    front = [r for r in cameras.readings if r.camera == "front"]
    fixes = [r for r in front if r.fix is not None]
    # 15 frames/s per camera over the hover and the flight; the fixes came from images.
    assert len(front) >= 15 * (record["flight_time"] + 4)
    assert record["tag_fixes"] == len(fixes) > 0
    assert any(r.target is not None for r in cameras.readings)
    # An action that started with a fix is followed with the fix's heading and accuracy: the
    # belief is rebuilt by rejection and the tree starts afresh (the next step's update).
    steps = record["records"]
    after_fix = [b["update"] for a, b in zip(steps, steps[1:]) if a["observation"] and a["observation"]["tag"] is not None]
    assert after_fix and all(u["rejection"] == u["particles"] > 0 and not u["node_in_tree"] and u["reused"] == 0 for u in after_fix), after_fix


def test_a_failing_camera_ends_the_mission_as_failed_with_the_error_naming_it():
    class Broken:
        rate = 10.0

        def frame(self, time, truth, readings):
            raise RuntimeError("lens cap on")

    record = ubnav.missions.run_mission(scenario(), TARGET, simulations=50, camera=Broken())
    assert record["outcome"] == "failed" and record["steps"] == 0
    assert [(e["kind"], e["detail"]) for e in record["events"]] == [("failed", "vehicle driver failed: the camera failed at t = 0.01 s: RuntimeError: lens cap on"), ("land", "failed")]
    assert ubnav.missions.outcome_line(record).endswith("; error: vehicle driver failed: the camera failed at t = 0.01 s: RuntimeError: lens cap on")


def test_rendered_frames_replayed_from_a_ros2_bag_give_the_same_detections(tmp_path):
    p = ScenarioPerception(scenario())
    cameras = RenderedCameras(p, TARGET, seed=7, keep_frames=True)
    poses = [_front_pose(0.6 + 0.05 * k, 10.0 * (k % 3)) for k in range(6)] + [(TARGET[0], TARGET[1] - 0.2 + 0.03 * k, 0.8, math.pi / 2) for k in range(4)]
    for k, pose in enumerate(poses):
        cameras.frame(k / 15.0 + 1e-6, pose, {"heading": pose[3]})
    assert len(cameras.frames) == 20
    bag = tmp_path / "replay"
    write_image_bag(bag, ((f"/camera/{name}/image_raw", t, image) for name, t, image in cameras.frames))
    for name in ("front", "down"):
        live = [r for r in cameras.readings if r.camera == name]
        replayed = [read(p, name, image, t, r.heading, r.pose) for (t, image), r in zip(RosBagSource(bag, f"/camera/{name}/image_raw"), live)]
        assert len(replayed) == len(live) == 10
        assert [round(t, 6) for t, _ in RosBagSource(bag, f"/camera/{name}/image_raw")] == [round(r.time, 6) for r in live]
        assert [r.tags for r in replayed] == [r.tags for r in live]
        for a, b in zip(live, replayed):
            assert (a.fix is None) == (b.fix is None) and (a.target is None) == (b.target is None)
            if a.fix is not None:
                assert np.array_equal(a.fix.position, b.fix.position)
            if a.target is not None:
                assert a.target.cell == b.target.cell
    assert sum(r.fix is not None for r in cameras.readings) >= 4
    with pytest.raises(ImageError, match="no topic /nope"):
        list(RosBagSource(bag, "/nope"))


def test_ubnav_detect_prints_one_json_object_per_image(tmp_path):
    p = ScenarioPerception(scenario())
    image = RenderedCameras(p, TARGET, seed=1).cameras["front"][1].render(_front_pose(0.9, 20.0))
    png, cal = tmp_path / "f.png", tmp_path / "front.yaml"
    cv2.imwrite(str(png), image)
    p.front.calibration.save(cal, "ros")
    out = subprocess.run([sys.executable, "-m", "ubnav", "detect", str(png), "--calibration", str(cal), "--scenario", FOUR, "--camera", "front", "--json"], capture_output=True, text=True, check=True).stdout
    doc = json.loads(out)
    assert doc["image"] == str(png)
    tag = doc["tags"][0]
    assert tag["id"] == 1 and np.array(tag["corners"]).shape == (4, 2) and np.array(tag["rotation"]).shape == (3, 3)
    # The tag 0.9 m away along the camera's z (forward), 20° off its normal.
    assert abs(np.linalg.norm(tag["position"]) - 0.9) < 0.02 and tag["position"][2] > 0.8
    assert np.linalg.norm(np.array(doc["uav"]["position"]) - _front_pose(0.9, 20.0)[:3]) < 0.05
    bad = subprocess.run([sys.executable, "-m", "ubnav", "detect", str(tmp_path / "missing.png"), "--calibration", str(cal), "--tag-size", "0.2"], capture_output=True, text=True)
    assert bad.returncode == 2 and "missing.png: no such file" in bad.stderr


def test_live_cameras_read_a_folder_and_hand_the_newest_detection_once(tmp_path):
    from ubnav.perception import FolderSource, LiveCameras, open_source

    p = ScenarioPerception(scenario())
    front = RenderedCameras(p, TARGET, seed=4).cameras["front"][1]
    folder = tmp_path / "front"
    folder.mkdir()
    for k, distance in enumerate((2.5, 0.8, 0.7)):
        cv2.imwrite(str(folder / f"{k:03}.png"), front.render(_front_pose(distance, 0.0)))
    assert isinstance(open_source(str(folder)), FolderSource)
    cameras = LiveCameras(p, front=FolderSource(folder))
    for t in cameras.threads:
        t.join(timeout=30)
    assert [r.fix is not None for r in cameras.readings] == [False, True, True] and not cameras.errors
    tag, cell = cameras.frame(1.0, None, {"heading": math.pi / 2})
    assert tag[0] == 1 and np.linalg.norm(np.array(tag[1]) - _front_pose(0.7, 0.0)[:3]) < 0.05 and cell is None
    assert cameras.frame(1.1, None, {"heading": math.pi / 2}) == (None, None)
    cameras.close()
    with pytest.raises(ImageError, match="no such device, video file, image folder or BAG:/TOPIC"):
        open_source(str(tmp_path / "nothing"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ImageError, match="holds no images"):
        FolderSource(tmp_path / "empty")


def test_a_video_file_is_a_camera_source(tmp_path):
    from ubnav.perception import VideoSource, open_source

    p = ScenarioPerception(scenario())
    front = RenderedCameras(p, TARGET, seed=4).cameras["front"][1]
    path = tmp_path / "front.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15.0, (640, 360))
    assert writer.isOpened()
    for k in range(5):
        writer.write(front.render(_front_pose(0.6 + 0.05 * k, 0.0)))
    writer.release()
    source = open_source(str(path))
    assert isinstance(source, VideoSource)
    frames = list(source)
    assert len(frames) == 5 and frames[0][1].shape == (360, 640, 3)
    assert [read(p, "front", image, t, math.pi / 2).fix.tag for t, image in frames] == [1] * 5
    with pytest.raises(ImageError, match="cannot be opened"):
        VideoSource(str(tmp_path / "none.avi"))


def test_a_real_vehicles_cameras_replace_its_landing_target_messages(tmp_path):
    """The fake PX4 reports the target only beside it at FAR; the vehicle's own downward
    camera (a source delivering a view of the target marker ten times a second) sees it at
    once, so the mission ends detected as soon as the flight starts."""
    from test_vehicles import FAR, fake_px4, free_port, scenario_file

    from ubnav.missions import fly_mission
    from ubnav.perception import LiveCameras

    path = scenario_file(tmp_path)
    sc = ubnav.load_scenario(path)
    p = ScenarioPerception(sc)
    below = (1.0, 1.0, 0.15)
    view = RenderedCameras(p, below, seed=1).cameras["down"][1]
    image = view.render((below[0], below[1] - 0.2, 0.9, math.pi / 2))

    class Camera:
        """A camera that keeps seeing the target, at 10 frames/s, until closed."""

        def __init__(self):
            self.closed = False

        def __iter__(self):
            k = 0
            while not self.closed and k < 300:
                time.sleep(0.1)
                k += 1
                yield k / 10.0, image

        def close(self):
            self.closed = True

    assert p.read_down(image) is not None
    port = free_port()
    cameras = LiveCameras(p, down=Camera())
    try:
        with fake_px4(path, FAR, port):
            record = fly_mission(sc, f"udp:127.0.0.1:{port}", FAR, seed=1, camera=cameras)
    finally:
        cameras.close()
    assert record["outcome"] == "detected", record["events"]
    assert record["flight_time"] < 1.0
    assert any(r.target is not None for r in cameras.readings) and not cameras.errors
