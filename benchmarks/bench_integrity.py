"""The integrity of the tracker's claims: one table over drives x frame rates x starts x cameras.

A claim is judged by how far it is from the truth against what it states: its covariance (a
claim beyond 3 sigma: chi-square 99.7 % of its (x, y, heading) error) and its protection
radius (``record.protection_m`` when the tracker gives one; "-" while it does not). The drives:

- ``lab``: the lab shuttle past five different marks (``simulate_drive``; the demo's drive);
- ``aisle coded`` / ``aisle equal``: 14 identical marks 0.7 m apart along a wall, at coded
  heights or all at one, 16 s east and 6 s back;
- ``mrclam``: real bearings to 15 landmarks at irregular places, the ids dropped so that every
  landmark is one and the same mark, odometry made from the motion-capture truth (3 % long,
  drifting 3° a metre; ``tests/mrclam.py``): the excerpt in ``tests/data/mrclam``, or with
  ``--mrclam DIR`` the longest stretch of each set in DIR (``set1/``, ``set2/``, ...).

The simulated drives are rendered at 5, 10 and 25 frames/s (the lab also at 15, the demo's
drive: ``vislandmark demo --drive``, seed 0) and recognised once per rate; each
is tracked from every start (``tight``: the truth at 0.1 m, 2°; ``loose``: the truth at 0.5 m,
10°, the command line's default; ``off``: 0.3 m and 3° from the truth at 0.3 m, 5°; ``none``)
with the camera with its ``mount_height`` (``height``), without (``no height``: a camera
file without it, the command line's default camera), and without it but with the targets'
sizes (``sizes``: each detection's range from its apparent size). MRCLAM gives bearings
(``no height``) and bearings with the dataset's ranges (``ranges``, 5 % noise stated), at the
dataset's own rate (about 10 events a second), from ``off`` (0.25 m, 3° off at 0.3 m, 5°) and
``none``.

Columns: frames; the share claimed and ambiguous; the median and p95 position error of the
claims (cm); the claims beyond 3 sigma and beyond the protection radius; the tracker's time a
frame (ms, the step alone: recognition is not counted).

    python benchmarks/bench_integrity.py [--quick] [--mrclam DIR] [--lab-duration 60]

``--quick`` (about two minutes, most of it rendering): the demo's drive (the lab, 60 s at 15
frames/s), the coded aisle at 10 frames/s, the excerpt.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np
from _common import print_table, single_thread

from vislandmark import Pose, Recognizer, Tracker, builtin_target
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.synth.drive import simulate_drive
from vislandmark.tracking.sightings import target_sizes

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import mrclam  # noqa: E402

CHI2_3_997 = 14.16
"""Chi-square 99.7 % for 3 degrees of freedom: a claim farther than this is beyond 3 sigma."""

STARTS = {
    "tight": ((0.0, 0.0), 0.1, 2.0),
    "loose": ((0.0, 0.0), 0.5, 10.0),
    "off": ((0.3, 3.0), 0.3, 5.0),
    "none": None,
}
"""Per start: ((offset metres, heading offset degrees), std metres, std degrees), or None."""

MRCLAM_OFF = ((0.25, 3.0), 0.3, 5.0)
"""The MRCLAM start: 0.25 m and 3° off, at 0.3 m and 5°."""

OFF_DIRECTION = math.radians(45.0)
"""Direction of an off start's position offset from the truth, radians."""


@dataclasses.dataclass
class Run:
    """One drive at one rate: what the tracker is given and the truth to score it."""

    name: str
    fps: str
    mark_map: object
    camera: object
    odometry: object
    stamps: np.ndarray
    truth: np.ndarray
    targets: list
    starts: dict
    cameras: dict
    """Per camera column: (camera, the targets' sizes or None, the detections of each frame)."""


def prior_of(truth0, start) -> Pose | None:
    """The prior of a start around the first true pose, or None."""
    if start is None:
        return None
    (offset, turn), std, std_deg = start
    x = truth0[0] + offset * math.cos(OFF_DIRECTION)
    y = truth0[1] + offset * math.sin(OFF_DIRECTION)
    cov = np.diag([std**2, std**2, math.radians(std_deg) ** 2])
    return Pose(x, y, truth0[2] + math.radians(turn), cov)


def simulated(name: str, drive, fps: float) -> Run:
    """A simulated drive recognised with its map's targets."""
    mark_map = drive.mark_map()
    targets = sorted({m.target for m in mark_map.marks})
    cam = drive.camera
    recognizer = Recognizer([builtin_target(t) for t in targets], pixel_aspect=cam.fy / cam.fx)
    found = [recognizer.recognize(drive.image(i)).detections for i in range(len(drive))]
    no_height = dataclasses.replace(cam, mount_height=None)
    sizes = target_sizes(builtin_target(t) for t in targets)
    return Run(
        name,
        f"{fps:g}",
        mark_map,
        cam,
        drive.odometry,
        np.asarray(drive.stamps, float),
        np.asarray(drive.truth, float),
        targets,
        STARTS,
        {
            "height": (cam, None, found),
            "no height": (no_height, None, found),
            "sizes": (no_height, sizes, found),
        },
    )


def simulated_runs(quick: bool, lab_duration: float) -> list[Run]:
    """The lab and the aisles at each rate."""
    rates = (15.0,) if quick else (5.0, 10.0, 15.0, 25.0)
    back = AislePath(start=2.0, end=9.5, forward_s=16.0, reverse_s=6.0, back=7.0)
    aisles = [("aisle coded", aisle_scene(14, heights="coded"))]
    if not quick:
        aisles.append(("aisle equal", aisle_scene(14)))
    runs = []
    for fps in rates:
        runs.append(simulated("lab", simulate_drive(lab_duration, fps), fps))
    for fps in (10.0,) if quick else (5.0, 10.0, 25.0):
        for name, scene in aisles:
            drive = aisle_drive(scene, back, fps=fps, camera_height=0.8)
            runs.append(simulated(name, drive, fps))
    return runs


def mrclam_runs(directory: Path | None) -> list[Run]:
    """The excerpt, or the longest stretch of each set under ``directory``."""
    sets = [("mrclam excerpt", mrclam.EXCERPT)]
    if directory is not None:
        sets = [(f"mrclam {d.name}", d) for d in sorted(Path(directory).iterdir()) if d.is_dir()]
    cam = mrclam.camera()
    runs = []
    for name, folder in sets:
        stretch = mrclam.stretches(mrclam.read(folder))[0]
        found = [mrclam.detections(stretch, i, cam) for i in range(len(stretch))]
        ranged = [mrclam.detections(stretch, i, cam, ranges=True) for i in range(len(stretch))]
        runs.append(
            Run(
                name,
                "~10",
                mrclam.mark_map(folder),
                cam,
                mrclam.odometry(stretch),
                stretch.stamps.astype(float),
                stretch.truth,
                [mrclam.TARGET],
                {"off": MRCLAM_OFF, "none": None},
                {"no height": (cam, None, found), "ranges": (cam, None, ranged)},
            )
        )
    return runs


def track(run: Run, start, variant):
    """The records of one pass with one camera column and the tracker's mean time a frame
    (seconds)."""
    camera, sizes, frames = variant
    tracker = Tracker(
        run.mark_map,
        camera,
        odometry=run.odometry,
        prior=prior_of(run.truth[0], start),
        recognized=run.targets,
        sizes=sizes,
    )
    records, spent = [], 0.0
    for i, found in enumerate(frames):
        t0 = time.perf_counter()
        records.append(tracker.step(found, float(run.stamps[i]), frame=i))
        spent += time.perf_counter() - t0
    return records, spent / max(len(frames), 1)


def row(run: Run, start: str, camera: str, records, per_frame: float) -> list:
    """The table's row of one pass."""
    n = len(records)
    errors, beyond_sigma, beyond_radius, radii = [], 0, 0, 0
    for r in records:
        if r.pose is None:
            continue
        e = r.pose.vector - run.truth[r.frame]
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        distance = math.hypot(e[0], e[1])
        errors.append(distance)
        beyond_sigma += float(e @ np.linalg.solve(r.pose.covariance, e)) > CHI2_3_997
        radius = getattr(r, "protection_m", None)
        if radius is None:
            radius = getattr(r.pose, "protection_m", None)
        if radius is not None:
            radii += 1
            beyond_radius += distance > radius
    errors = np.array(errors)
    claimed = len(errors)
    return [
        run.name,
        run.fps,
        start,
        camera,
        n,
        f"{100 * claimed / n:.1f}",
        f"{100 * sum(r.state == 'ambiguous' for r in records) / n:.1f}",
        f"{np.median(errors) * 100:.1f}" if claimed else "-",
        f"{np.percentile(errors, 95) * 100:.1f}" if claimed else "-",
        beyond_sigma,
        beyond_radius if radii else "-",
        f"{per_frame * 1000:.2f}",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one rate, fewer drives")
    parser.add_argument("--mrclam", type=Path, default=None, help="folder of MRCLAM sets")
    parser.add_argument("--lab-duration", type=float, default=60.0, help="lab drive, seconds")
    parser.add_argument(
        "--only", default="", help="run only the drives whose name holds this text (mrclam)"
    )
    args = parser.parse_args()
    single_thread()
    runs = mrclam_runs(args.mrclam)
    if "mrclam" not in args.only:
        runs = simulated_runs(args.quick, args.lab_duration) + runs
    runs = [run for run in runs if args.only in run.name]
    rows = []
    for run in runs:
        for start, given in run.starts.items():
            for camera, cam in run.cameras.items():
                records, per_frame = track(run, given, cam)
                rows.append(row(run, start, camera, records, per_frame))
                print(" ".join(str(c) for c in rows[-1]), file=sys.stderr, flush=True)
    header = [
        "drive",
        "fps",
        "start",
        "camera",
        "frames",
        "claimed %",
        "ambiguous %",
        "median cm",
        "p95 cm",
        "> 3 sigma",
        "> radius",
        "ms a frame",
    ]
    print_table("integrity of the claims (errors of the claimed poses)", header, rows)


if __name__ == "__main__":
    main()
