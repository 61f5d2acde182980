"""``ubnav calibrate`` and ``ubnav detect``, and the camera sources of ``ubnav run --vehicle``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ubnav.perception.calibration import BOARDS, calibrate, load_calibration, read_grey
from ubnav.perception.detect import TagDetector


def cmd_calibrate(args: argparse.Namespace, console) -> int:
    calibration, skipped = calibrate(args.images, board=args.board, columns=args.columns, rows=args.rows, square=args.square, marker=args.marker, dictionary=args.dictionary)
    calibration.save(args.out, args.format)
    used = len(args.images) - len(skipped)
    console.print(f"calibrated from {used} of {len(args.images)} images: RMS reprojection error {calibration.rms:.3f} px, fx {calibration.matrix[0, 0]:.1f}, fy {calibration.matrix[1, 1]:.1f} px; written to {args.out}")
    for path in skipped:
        console.print(f"  board not found in {path}")
    return 0


def cmd_detect(args: argparse.Namespace, console) -> int:
    if args.scenario is None and args.tag_size is None:
        raise ValueError("ubnav detect needs --tag-size M or --scenario S (with --camera front|down)")
    calibration = load_calibration(args.calibration)
    perception = None
    if args.scenario is not None:
        from ubnav.perception.scenario import ScenarioPerception
        from ubnav.scenarios import load_scenario

        perception = ScenarioPerception(load_scenario(args.scenario))
    detector = TagDetector(calibration, args.dictionary or (perception.dictionary if perception else "DICT_4X4_50"), default_size=args.tag_size)
    if perception is not None and args.tag_size is None:
        detector.sizes = {i: t.size for i, t in perception.tags.items()}
        if perception.target["kind"] == "marker":
            detector.sizes[perception.target["marker_id"]] = perception.target["size"]
    for path in args.images:
        image = read_grey(path) if perception is None or perception.target["kind"] != "colour" else _colour(path)
        out = {"image": str(path), "tags": [d.as_json() for d in detector.detect(image)], "target": None}
        if perception is not None:
            out.update(_scenario_reading(perception, args.camera, calibration, image))
        if args.json:
            sys.stdout.write(json.dumps(out) + "\n")
        else:
            tags = ", ".join(f"{t['id']}" + (f" at {_fmt(t['position'])} m" if "position" in t else "") for t in out["tags"]) or "none"
            console.print(f"{path}: tags {tags}" + (f"; UAV at {_fmt(out['uav']['position'])} m heading {out['uav']['heading_deg']:.1f}°" if out.get("uav") else "") + (f"; target in cell {out['target']['cell']}" if out.get("target") else ""))
    return 0


def _colour(path):
    import cv2

    from ubnav.perception.calibration import ImageError

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ImageError(f"{path}: {'no such file' if not Path(path).exists() else 'not an image OpenCV can read'}")
    return image


def _scenario_reading(perception, camera: str, calibration, image) -> dict:
    """The implied UAV pose (front camera) or the target (down camera), with the image's own
    calibration in place of the scenario's."""
    if camera == "front":
        perception.front.calibration = calibration
        for d in perception.detectors.values():
            d.calibration = calibration
        _, fixes = perception.read_front(image)
        return {"uav": fixes[0].as_json() if fixes else None}
    perception.down.calibration = calibration
    perception.target_detector.calibration = calibration
    target = perception.read_down(image)
    return {"target": target.as_json() if target else None}


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


def add_commands(sub) -> None:
    cal = sub.add_parser("calibrate", help="measure a camera calibration from images of a chessboard or ChArUco board and write it (OpenCV FileStorage or ROS camera_info YAML)")
    cal.add_argument("images", nargs="+", metavar="IMAGE")
    cal.add_argument("--board", choices=BOARDS, default="chessboard")
    cal.add_argument("--columns", type=int, default=9, help="chessboard: inner corners across; ChArUco: squares across (default 9)")
    cal.add_argument("--rows", type=int, default=6, help="chessboard: inner corners down; ChArUco: squares down (default 6)")
    cal.add_argument("--square", type=float, default=0.025, help="the square's side (m)")
    cal.add_argument("--marker", type=float, help="ChArUco: the marker's side (m; default 0.75 of --square)")
    cal.add_argument("--dictionary", default="DICT_4X4_50", help="ChArUco: the markers' ArUco dictionary")
    cal.add_argument("--format", choices=("opencv", "ros"), default="opencv")
    cal.add_argument("--out", default="camera.yaml", metavar="FILE")
    det = sub.add_parser("detect", help="AR tags (and with --scenario the UAV pose or the target) in images, one line or JSON object per image")
    det.add_argument("images", nargs="+", metavar="IMAGE")
    det.add_argument("--calibration", required=True, metavar="FILE", help="OpenCV FileStorage or ROS camera_info YAML")
    det.add_argument("--tag-size", type=float, metavar="M", help="the markers' side (m) for their poses")
    det.add_argument("--scenario", metavar="S", help="a scenario: its tags' sizes and poses give the UAV pose (front) or its target is looked for (down)")
    det.add_argument("--camera", choices=("front", "down"), default="front")
    det.add_argument("--dictionary", help="ArUco dictionary (default: the scenario's, else DICT_4X4_50)")
    det.add_argument("--json", action="store_true")


def live_cameras(scenario, front: str | None, down: str | None):
    """The vehicle's cameras from ``--front-camera`` / ``--down-camera`` sources, or None."""
    if front is None and down is None:
        return None
    from ubnav.perception.cameras import LiveCameras
    from ubnav.perception.scenario import ScenarioPerception
    from ubnav.perception.sources import open_source

    return LiveCameras(ScenarioPerception(scenario), open_source(front) if front else None, open_source(down) if down else None)
