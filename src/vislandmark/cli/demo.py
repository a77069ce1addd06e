"""``vislandmark demo``: a simulated lab scene end to end, compared with its ground truth."""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from .. import synth, viz
from ..pose import locate
from ..recognition.recognizer import Detection, Recognizer
from ..synth import FeatureTruth, MarkTruth
from ..targets import builtin_targets
from ._options import EXIT_OK, InputError, add_out_option, display_name, make_folder

RUNS = 50
"""Recognitions timed for the printed median."""
SIGMA = float(np.radians(0.05))
"""Bearing noise the demo assumes, radians: 0.05°, about 0.8 px of the thesis camera."""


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
            "line-analysis figure and the scene's map into -o/--out."
        ),
    )
    add_out_option(
        p,
        "DIR",
        "folder for frame.png, overlay.png, line.png and map.yaml (default ./demo-out)",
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
    p.set_defaults(run=run)


def match_truth(
    detections: Sequence[Detection], truth: Sequence[MarkTruth]
) -> list[tuple[Detection, FeatureTruth | None, MarkTruth | None]]:
    """Each detection with the nearest feature in view of the same target, and its mark.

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
        f, m = min(same, key=lambda fm: math.hypot(fm[0].center[0] - u, fm[0].center[1] - v))
        out.append((det, f, m))
    return out


def run(args: argparse.Namespace) -> int:
    """Render, recognise, compare, locate, and write the files."""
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
    _print_comparison(result.detections, frame.truth, view.camera)

    marks = scene.mark_map(description=f"marks of the simulated scene {args.scene!r}")
    location = locate(result.detections, view.camera, marks, sigma=SIGMA)
    if location.pose is not None:
        pose = location.pose
        sx, sy, sh = pose.std
        print(
            f"pose from {len(location.used)} marks: x {pose.x:.3f} m, y {pose.y:.3f} m, "
            f"heading {np.degrees(pose.heading):.2f}° (std {100 * sx:.1f} cm, "
            f"{100 * sy:.1f} cm, {np.degrees(sh):.2f}°)"
        )
        print(
            f"true pose:          x {view.x:.3f} m, y {view.y:.3f} m, "
            f"heading {np.degrees(view.heading):.2f}°"
        )
    else:
        print(f"no pose: {location.message}")

    marks.save(out / "map.yaml")
    truth = [(f.target, f.center) for t in frame.truth for f in t.features]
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
    print(f"wrote {written} (row {row}) and {display_name(out / 'map.yaml')}")
    return EXIT_OK


def _median_ms(recognizer: Recognizer, image: np.ndarray) -> float:
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        recognizer.recognize(image)
        times.append((time.perf_counter() - start) * 1000.0)
    return float(np.median(times))


def _print_comparison(detections, truth, camera) -> None:
    print(
        f"  {'target':<18} {'u':>7} {'v':>7} {'true u':>7} {'true v':>7} {'error px':>8} "
        f"{'dist m':>6} {'bearing°':>8} {'true°':>7}"
    )
    for det, feature, mark in match_truth(detections, truth):
        u, v = det.center
        bearing = np.degrees(camera.bearing(u, v))
        if feature is None:
            print(
                f"  {det.target:<18} {u:7.1f} {v:7.1f} {'-':>7} {'-':>7} {'-':>8} {'-':>6} "
                f"{bearing:8.2f} {'-':>7}  (no such mark)"
            )
            continue
        tu, tv = feature.center
        print(
            f"  {det.target:<18} {u:7.1f} {v:7.1f} {tu:7.1f} {tv:7.1f} "
            f"{math.hypot(tu - u, tv - v):8.2f} {mark.distance:6.2f} {bearing:8.2f} "
            f"{np.degrees(mark.bearing):7.2f}"
        )
    shown = {f.target for t in truth for f in t.features}
    missed = sorted(shown - {d.target for d in detections})
    if missed:
        print(f"  not recognised: {', '.join(missed)}")
