"""The measurements of docs/perception.md, each printed as a Markdown table:

    python -m ubnav.perception.study accuracy     # fix errors over distance and viewing angle
    python -m ubnav.perception.study robustness   # detection rate against blur and noise
    python -m ubnav.perception.study speed        # detection and pose per 640 × 480 frame
    python -m ubnav.perception.study missions --runs 40 --out out/perception-missions  # [--start X,Y,Z]
    python -m ubnav.perception.study replay --out out/perception-replay  # takes off near tag T1

Every image is rendered from a known pose of the four-obstacle scenario's tag T1 (the front
camera with the scenario's distorted test lens below, 640 × 360, noise 2, blur 0.5), seeded.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import time
import warnings
from pathlib import Path

import cv2
import numpy as np

import ubnav
from ubnav.perception.calibration import Calibration
from ubnav.perception.cameras import RenderedCameras, read
from ubnav.perception.render import Degradation, RenderedCamera
from ubnav.perception.scenario import ScenarioPerception

FOUR = "paper-four-obstacles-tags"
T1 = np.array([3.0, 1.9, 0.8])
TARGET = (2.65, -2.33, 0.15)
# A lens with visible barrel distortion (k1 = -0.12) and the front camera's fields of view.
LENS = np.array([-0.12, 0.03, 0.0005, -0.0003, 0.0])


def test_lens(width: int = 640, height: int = 360) -> Calibration:
    ideal = Calibration.ideal(width, height, math.tan(math.radians(40)), math.tan(math.radians(40)) * height / width)
    return Calibration(ideal.matrix, LENS, width, height)


def perception(calibration: Calibration, out: Path) -> ScenarioPerception:
    """The four-obstacle scenario's perception with ``calibration`` for its front camera, the
    gate opened to 3.5 m and 80° so that every pose of the table gives a fix."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "front.yaml"
    calibration.save(path)
    base = ubnav.Scenario.builtin(FOUR).to_toml()
    doc = base.replace('calibration = ""', f'calibration = "{path}"', 1)
    doc = doc.replace("range = 1.0", "range = 3.5", 1).replace("max_incidence_deg = 60.0", "max_incidence_deg = 80.0", 1)
    # The front camera's resolution is the calibration's (its table comes before the down camera's).
    doc = doc.replace("resolution = [640, 360]", f"resolution = [{calibration.width}, {calibration.height}]", 1)
    p = ScenarioPerception(ubnav.Scenario.from_toml(doc, "study"))
    # The stated uncertainty stays the scenario's, referred to the default 1 m range.
    p.uncertainty = dataclasses.replace(p.uncertainty, reference_distance=1.0, max_viewing_angle=math.radians(60))
    return p


def front_pose(distance: float, angle_deg: float, ahead: float = 0.15):
    a = math.radians(angle_deg)
    cam = T1 + distance * np.array([math.sin(a), -math.cos(a), 0.0])
    heading = math.atan2(T1[1] - cam[1], T1[0] - cam[0])
    return (*(cam - ahead * np.array([math.cos(heading), math.sin(heading), 0.0])), heading)


def accuracy(args) -> None:
    p = perception(test_lens(), Path(args.out))
    camera = RenderedCameras(p, TARGET, seed=args.seed).cameras["front"][1]
    rng = np.random.default_rng(args.seed)
    print("| distance (m) | angle (°) | detected | position error, IMU heading: mean / 95% (cm) | position error, tag only: mean / 95% (cm) | heading error: mean / 95% (°) | stated sd: position (cm) / heading (°) |")
    print("|---|---|---|---|---|---|---|")
    for d in (0.5, 1.0, 1.5, 2.0, 3.0):
        for angle in (0, 15, 30, 45, 60):
            imu, tag, heading, n = [], [], [], 0
            sd = None
            for _ in range(args.frames):
                pose = front_pose(d, angle)
                measured = pose[3] + math.radians(0.5) * rng.standard_normal()
                image = camera.render(pose, rng)
                detections, fixes = p.read_front(image, measured)
                if not fixes:
                    continue
                n += 1
                imu.append(np.linalg.norm(fixes[0].position - pose[:3]) * 100)
                heading.append(abs(math.degrees(fixes[0].heading - pose[3])))
                _, alone = p.read_front(image)
                tag.append(np.linalg.norm(alone[0].position - pose[:3]) * 100)
                sd = (fixes[0].position_sd * 100, math.degrees(fixes[0].heading_sd))
            stats = lambda v: f"{statistics.fmean(v):.2f} / {np.percentile(v, 95):.2f}" if v else "–"
            print(f"| {d} | {angle} | {n}/{args.frames} | {stats(imu)} | {stats(tag)} | {stats(heading)} | {f'{sd[0]:.1f} / {sd[1]:.1f}' if sd else '–'} |")


def robustness(args) -> None:
    p = perception(test_lens(), Path(args.out))
    scene = p.scene(TARGET)
    rng = np.random.default_rng(args.seed)
    blurs, noises = (0.0, 1.0, 2.0, 3.0, 4.0), (0.0, 5.0, 10.0, 20.0, 40.0)
    print("| blur sd (px) \\ noise sd (grey levels) | " + " | ".join(f"{n:g}" for n in noises) + " |")
    print("|---|" + "---|" * len(noises))
    for blur in blurs:
        row = []
        for noise in noises:
            camera = RenderedCamera(scene, p.front.calibration, p.front.mounting, Degradation(noise, blur, 1.0, 0.05))
            hits = 0
            for k in range(args.frames):
                pose = front_pose(0.6 + 1.4 * k / max(args.frames - 1, 1), 30.0 * (k % 3) - 30.0)
                detections, _ = p.read_front(camera.render(pose, rng), pose[3])
                hits += any(d.id == 1 for d in detections)
            row.append(f"{hits / args.frames:.0%}")
        print(f"| {blur:g} | " + " | ".join(row) + " |")
    print(f"\nDetection rate of tag 1 over {args.frames} frames per cell, 0.6–2.0 m, −30°, 0°, +30°.")


def speed(args) -> None:
    cv2.setNumThreads(1)
    calibration = test_lens(640, 480)
    with warnings.catch_warnings():
        # 4:3 frames are taller than the planner's 16:9 front camera, as meant here.
        warnings.simplefilter("ignore")
        p = perception(calibration, Path(args.out))
    camera = RenderedCameras(p, TARGET, seed=args.seed).cameras["front"][1]
    rng = np.random.default_rng(args.seed)
    frames = [camera.render(front_pose(0.6 + 0.1 * (k % 15), 10.0 * (k % 5)), rng) for k in range(args.frames)]
    empty = [camera.render((4.5, 6.0, 0.8, -math.pi / 2), rng) for _ in range(10)]
    # The thread's CPU time is what one core spends on a frame; the wall-clock time adds what
    # other processes on a shared machine take of that core meanwhile.
    for name, images, heading in (("one tag in view", frames, math.pi / 2), ("no tag in view", empty, -math.pi / 2)):
        cpu, wall = [], []
        for image in images:
            start, start_cpu = time.perf_counter(), time.thread_time()
            p.read_front(image, heading)
            cpu.append((time.thread_time() - start_cpu) * 1000)
            wall.append((time.perf_counter() - start) * 1000)
        summary = lambda t: f"median {statistics.median(t):.2f} ms, 95% {np.percentile(t, 95):.2f} ms"  # noqa: E731
        print(f"{name}: detection, pose and fix per 640 × 480 frame: CPU time {summary(cpu)}; wall clock {summary(wall)} ({len(images)} frames, one OpenCV thread)")
    times = []
    for k in range(20):
        start = time.perf_counter()
        camera.render(front_pose(1.0, 0.0), rng)
        times.append((time.perf_counter() - start) * 1000)
    print(f"rendering one 640 × 480 frame: median {statistics.median(times):.2f} ms")


def missions(args) -> None:
    from ubnav.missions import evaluate

    out = Path(args.out)
    text = ubnav.Scenario.builtin(FOUR).to_toml()
    if args.start:
        text = text.replace("start = [3.0, 0.55, 0.7]", f"start = [{args.start}]", 1)
    rows = {}
    for mode in ("synthetic", "rendered"):
        scenario = ubnav.Scenario.from_toml(text.replace('camera = "synthetic"', f'camera = "{mode}"', 1), f"{FOUR} ({mode})")
        rows[mode] = evaluate(scenario, solvers=args.solvers.split(","), targets=[TARGET], runs=args.runs, out_dir=out / mode, jobs=args.jobs, seed=args.seed, simulations=args.simulations)
    print("| solver | camera | runs | success | collision | timeout | mean flight time (s) | tag fixes per mission |")
    print("|---|---|---|---|---|---|---|---|")
    for mode, summary in rows.items():
        for row in summary:
            runs = [json.loads((out / mode / "runs" / f"{row['solver']}-target0-run{k:03}.json").read_text()) for k in range(args.runs)]
            fixes = statistics.fmean(r["tag_fixes"] for r in runs)
            print(f"| {row['solver']} | {mode} | {row['runs']} | {row['success_rate']:.1%} | {row['collision_rate']:.1%} | {row['timeout_rate']:.1%} | {row['flight_time_mean'] or float('nan'):.1f} | {fixes:.1f} |")


def replay(args) -> None:
    from ubnav.missions import run_mission
    from ubnav.perception.sources import RosBagSource, write_image_bag

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # Taking off 0.75 m in front of T1's tag, so that the mission has tag fixes to replay.
    text = ubnav.Scenario.builtin(FOUR).to_toml().replace('camera = "synthetic"', 'camera = "rendered"', 1)
    sc = ubnav.Scenario.from_toml(text.replace("start = [3.0, 0.55, 0.7]", "start = [3.0, 1.0, 0.8]", 1), FOUR)
    p = ScenarioPerception(sc)
    cameras = RenderedCameras(p, TARGET, seed=args.seed, keep_frames=True)
    record = run_mission(sc, TARGET, simulations=args.simulations, seed=args.seed, camera=cameras)
    bag = out / "cameras"
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    write_image_bag(bag, ((f"/camera/{name}/image_raw", t, image) for name, t, image in cameras.frames))
    same = total = 0
    for name in ("front", "down"):
        live = [r for r in cameras.readings if r.camera == name]
        for r, (t, image) in zip(live, RosBagSource(bag, f"/camera/{name}/image_raw")):
            again = read(p, name, image, t, r.heading, r.pose)
            total += 1
            same += _same(r, again, name)
    print(f"mission: {record['outcome']} after {record['flight_time']:.1f} s, {record['tag_fixes']} tag fixes from {sum(r.fix is not None for r in cameras.readings)} front frames with a fix; {len(cameras.frames)} frames written to {bag}")
    print(f"replayed from the bag: {same} of {total} frames give the same detections")


def _same(a, b, camera: str) -> bool:
    """The same markers, the same fix and the same target cell."""
    if camera == "front":
        return a.tags == b.tags and (a.fix is None) == (b.fix is None) and (a.fix is None or (a.fix.tag == b.fix.tag and np.array_equal(a.fix.position, b.fix.position)))
    return (a.target is None) == (b.target is None) and (a.target is None or a.target.cell == b.target.cell)


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m ubnav.perception.study", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("study", choices=("accuracy", "robustness", "speed", "missions", "replay"))
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--solvers", default="pomcp,abt")
    parser.add_argument("--simulations", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--start", default="", help="missions: the take-off point x,y,z (m) instead of the scenario's")
    parser.add_argument("--out", default="out/perception-study")
    args = parser.parse_args()
    globals()[args.study](args)


if __name__ == "__main__":
    main()
