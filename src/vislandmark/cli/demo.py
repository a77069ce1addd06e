"""``vislandmark demo``: a simulated lab scene end to end, compared with its ground truth."""

from __future__ import annotations

import argparse
import math
import shutil
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from .. import synth, viz
from ..apps.recording import record_drive
from ..apps.track import track
from ..recognition.recognizer import Detection, Recognizer
from ..sources import read_odometry
from ..synth import FeatureTruth, MarkTruth
from ..synth.drive import simulate_drive
from ..targets import builtin_targets
from ..tracking import locate
from ._drive import CAMERA_BESIDE
from ._options import (
    EXIT_OK,
    InputError,
    add_out_option,
    add_sigma_option,
    display_name,
    make_folder,
    sigma_from,
)

RUNS = 50
"""Recognitions timed for the printed median."""

DRIVE_SECONDS = 60.0
"""Length of the ``--drive`` drive, seconds."""

DRIVE_FPS = 15.0
"""Frames per second of the ``--drive`` drive, the slowest of a camera's 15-30: rendering
(about 28 ms a frame) dominates the demo's time, about half a minute."""


def add_parser(sub) -> None:
    """Register the command."""
    names = synth.scene_names()
    p = sub.add_parser(
        "demo",
        help="simulated lab scene end to end: recognise, compare with the truth, locate",
        description=(
            "Render a simulated scene of the thesis's lab (no camera needed), recognise every "
            "built-in target, print the detections beside the ground truth (pixels, metres, "
            "degrees) and, where three or more mapped marks are recognised, the vehicle pose "
            "beside the true one. Writes the frame, an overlay of the detections, a "
            "line-analysis figure and the scene's map into -o/--out. With --drive: simulates a "
            f"{DRIVE_SECONDS:g} s shuttle drive through the lab at {DRIVE_FPS:g} frames/s "
            "(a slow camera's rate, to keep rendering to about 25 s) with odometry 3%% long "
            "and drifting 3°/m, writes it as drive/ (a ROS 2 MCAP bag) with map.yaml and "
            "camera.yaml (the camera, with its mount height), runs "
            "track on it and prints the error table against the truth, beside odometry alone."
        ),
    )
    add_out_option(
        p,
        "DIR",
        "folder for frame.png, overlay.png, line.png and map.yaml, with --drive drive/, "
        "map.yaml and camera.yaml; its files are replaced, drive/ only with --force "
        "(default ./demo-out)",
        default="demo-out",
    )
    p.add_argument(
        "--scene",
        default="lab",
        choices=names,
        metavar="NAME",
        help="scene to render: " + ", ".join(names) + " (default lab)",
    )
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument(
        "--drive",
        action="store_true",
        help=f"a {DRIVE_SECONDS:g} s simulated drive as a bag, tracked, with its error table "
        "(about 30 s; needs vislandmark[ros])",
    )
    add_sigma_option(p)
    p.set_defaults(run=run)


def match_truth(
    detections: Sequence[Detection], truth: Sequence[MarkTruth]
) -> list[tuple[Detection, FeatureTruth | None, MarkTruth | None]]:
    """Each detection with the feature in view of the same target whose reported point
    (:attr:`~vislandmark.synth.FeatureTruth.point`) is nearest, and its mark.

    Returns
    -------
    list of (Detection, FeatureTruth or None, MarkTruth or None)
        None, None for a detection of a target no mark in view shows.
    """
    features = [(f, mark) for mark in truth for f in mark.features]
    out = []
    for det in detections:
        same = [(f, m) for f, m in features if f.target == det.target]
        if not same:
            out.append((det, None, None))
            continue
        u, v = det.center
        f, m = min(same, key=lambda fm: math.hypot(fm[0].point[0] - u, fm[0].point[1] - v))
        out.append((det, f, m))
    return out


def run(args: argparse.Namespace) -> int:
    """Render, recognise, compare, locate, and write the files."""
    sigma = sigma_from(args)
    if args.drive:
        return run_drive(args, sigma)
    recognizer = Recognizer(builtin_targets())
    out = Path(args.out)
    make_folder(out, "-o/--out")
    scene, view, _ = synth.lab_scene(args.scene)
    frame = synth.render_lab(args.scene, seed=args.seed)
    result = recognizer.recognize(frame.image)
    elapsed = _median_ms(recognizer, frame.image)
    height, width = frame.image.shape
    print(
        f"scene {args.scene!r}: {width} x {height}, {len(frame.truth)} marks in view, all "
        f"{len(recognizer.targets)} built-in targets recognised in {elapsed:.2f} ms (median of "
        f"{RUNS} runs)"
    )
    marks = scene.mark_map(description=f"marks of the simulated scene {args.scene!r}")
    _print_comparison(result.detections, frame.truth, view.camera, marks)
    location = locate(result.detections, view.camera, marks, sigma=sigma)
    if location.pose is not None:
        pose = location.pose
        sx, sy, sh = pose.std
        print(
            f"pose from {len(location.used)} marks: x {pose.x:.3f} m, y {pose.y:.3f} m, "
            f"heading {np.degrees(pose.heading):.2f}° (std {100 * sx:.1f} cm, "
            f"{100 * sy:.1f} cm, {np.degrees(sh):.2f}°, for a bearing noise of "
            f"{np.degrees(sigma):g}°, --sigma)"
        )
        print(
            f"true pose:          x {view.x:.3f} m, y {view.y:.3f} m, "
            f"heading {np.degrees(view.heading):.2f}°"
        )
    else:
        print(f"no pose: {location.message}")

    if marks.marks:
        marks.save(out / "map.yaml")
    truth = [(f.target, f.point) for t in frame.truth for f in t.features]
    row = int(round(result.detections[0].center[1])) if result.detections else height // 2
    images = {
        "frame.png": frame.image,
        "overlay.png": viz.draw_detections(frame.image, result, truth=truth),
        "line.png": viz.line_analysis_image(viz.analyse_line(frame.image, row)),
    }
    for name, image in images.items():
        if not cv2.imwrite(str(out / name), image):
            raise InputError(f"{display_name(out / name)}: cannot be written")
    written = ", ".join(display_name(out / name) for name in images)
    if marks.marks:
        print(f"wrote {written} (row {row}) and {display_name(out / 'map.yaml')}")
    else:
        print(f"wrote {written} (row {row}); no map: no mark of the scene is recognisable")
    return EXIT_OK


def run_drive(args: argparse.Namespace, sigma: float) -> int:
    """Simulate a drive, write it as a bag, track it and print the errors against the truth."""
    out = Path(args.out)
    make_folder(out, "-o/--out")
    bag = out / "drive"
    if bag.exists() and not args.force:
        raise InputError(
            f"-o/--out {display_name(out)}: holds a drive/ already; give --force to replace it"
        )
    drive = simulate_drive(DRIVE_SECONDS, DRIVE_FPS, seed=args.seed)
    mark_map = drive.mark_map()
    mark_map.save(out / "map.yaml")
    drive.camera.save(out / CAMERA_BESIDE)
    if bag.is_dir():
        shutil.rmtree(bag)
    elif bag.exists():
        bag.unlink()
    p = drive.params
    print(
        f"simulated drive: {DRIVE_SECONDS:g} s at {DRIVE_FPS:g} frames/s ({len(drive)} frames), "
        f"odometry {100 * p['scale_error']:.0f}% long and drifting "
        f"{np.degrees(p['heading_drift']):.1f}°/m",
        flush=True,
    )
    tick = time.perf_counter()
    record_drive(drive, bag, "mcap")
    seconds = time.perf_counter() - tick
    print(f"rendered and wrote {display_name(bag)} in {seconds:.1f} s", flush=True)
    odometry = read_odometry(bag)
    tick = time.perf_counter()
    records = list(track(bag, mark_map, camera=drive.camera, odometry=odometry, sigma=sigma))
    elapsed = time.perf_counter() - tick
    print(
        f"tracked {len(records)} frames in {elapsed:.2f} s ({len(records) / elapsed:.0f} "
        "frames/s, one core, decoding included)"
    )
    posed = [i for i, r in enumerate(records) if r.pose is not None]
    if not posed:
        print("the track never started: no frame resolved four marks")
        return EXIT_OK
    first = posed[0]
    est = np.array([[records[i].pose.x, records[i].pose.y, records[i].pose.heading] for i in posed])
    table = [("track", est), ("odometry alone", drive.dead_reckoning()[posed])]
    print(
        f"frames with a pose: {len(posed)} of {len(records)} (from frame {first}, "
        f"{records[first].stamp - records[0].stamp:.2f} s); errors against the truth:"
    )
    print(
        f"  {'':<16} {'median cm':>9} {'p95 cm':>7} {'max cm':>7} {'heading median °':>16} "
        f"{'heading p95 °':>13}"
    )
    for name, poses in table:
        d, h = drive.pose_errors(poses, posed)
        d, h = d * 100, np.degrees(h)
        print(
            f"  {name:<16} {np.median(d):9.2f} {np.percentile(d, 95):7.2f} {d.max():7.2f} "
            f"{np.median(h):16.3f} {np.percentile(h, 95):13.3f}"
        )
    print(
        f"wrote {display_name(bag)}, {display_name(out / 'map.yaml')} and "
        f"{display_name(out / CAMERA_BESIDE)} (the camera, which track and survey use beside "
        "the drive)"
    )
    return EXIT_OK


def _median_ms(recognizer: Recognizer, image: np.ndarray) -> float:
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        recognizer.recognize(image)
        times.append((time.perf_counter() - start) * 1000.0)
    return float(np.median(times))


def _print_comparison(detections, truth, camera, marks) -> None:
    """The detections beside the truth; each with the map id it stands for, or why none."""
    mapped = {m.id: m.target for m in marks.marks}
    print(
        f"  {'target':<18} {'u':>7} {'v':>7} {'true u':>7} {'true v':>7} {'error px':>8} "
        f"{'dist m':>6} {'bearing°':>8} {'true°':>7}  map"
    )
    for det, feature, mark in match_truth(detections, truth):
        u, v = det.center
        bearing = np.degrees(camera.bearing(u, v))
        if feature is None:
            print(
                f"  {det.target:<18} {u:7.1f} {v:7.1f} {'-':>7} {'-':>7} {'-':>8} {'-':>6} "
                f"{bearing:8.2f} {'-':>7}  - (no mark in view shows this target)"
            )
            continue
        tu, tv = feature.point
        if mapped.get(mark.id) == det.target:
            where = mark.id
        elif mark.id in mapped:
            where = f"- (a second feature of {mark.id}, mapped as {mapped[mark.id]})"
        else:
            where = "- (its mark is not on the map)"
        print(
            f"  {det.target:<18} {u:7.1f} {v:7.1f} {tu:7.1f} {tv:7.1f} "
            f"{math.hypot(tu - u, tv - v):8.2f} {mark.distance:6.2f} {bearing:8.2f} "
            f"{np.degrees(mark.bearing):7.2f}  {where}"
        )
    shown = {f.target for t in truth for f in t.features}
    missed = sorted(shown - {d.target for d in detections})
    if missed:
        print(f"  not recognised: {', '.join(missed)}")
