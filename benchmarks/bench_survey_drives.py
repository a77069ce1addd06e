"""The survey on drives as a new user records them: the demo's drive and the aisle at several
frame rates, through the whole front-end (recognised frames in, the map out).

Rows:

- ``demo``: the lab shuttle ``vislandmark demo --drive`` records (60 s at 15 frames/s),
  surveyed from its three marks W1, G1, M1 known (no start pose), and from the start pose
  alone (0.3 m, 5°);
- ``aisle``: 40 identical marks at coded heights, 27 m in 40 s (the README's survey example),
  rendered at 5, 10 and 25 frames/s, with Q3, Q4, Q20, Q36 known and the start given to
  0.3 m and 5°;
- ``aisle, truth's sightings``: 14 identical marks at one height, odometry 3 % long, the
  start alone given to 0.1 m and 2°, sightings from the truth (0.1° of noise) without and with
  ranges (2 % of noise): what ranges do to the scale.

A ``sizes`` row measures each detection's range from its target's size on the rendered frames
(``survey --ranges``).

Columns: marks placed, the physical marks cut into more than one placed mark (fragments),
median and largest error of the marks seen with 10° of parallax or more, conflicting
detections dropped, and the median stated std along the wall (x) and in depth (y).

    python benchmarks/bench_survey_drives.py
"""

from __future__ import annotations

import collections
import math
import time

import numpy as np
from _common import print_table, single_thread

from vislandmark.mapping import Sighting, estimate_map, survey_detections
from vislandmark.pose import MarkMap, Pose
from vislandmark.recognition import Recognizer
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.synth.drive import simulate_drive
from vislandmark.targets import builtin_targets
from vislandmark.tracking.sightings import target_sizes

DEMO_KNOWN = ("W1", "G1", "M1")
AISLE_KNOWN = ("Q3", "Q4", "Q20", "Q36")


def _start(drive, std_xy, std_deg) -> Pose:
    x, y, h = drive.truth[0]
    return Pose(x, y, h, np.diag([std_xy**2, std_xy**2, math.radians(std_deg) ** 2]))


def _seen(drive):
    recognizer = Recognizer(builtin_targets(), pixel_aspect=drive.camera.fy / drive.camera.fx)
    return [
        (drive.camera, recognizer.recognize(drive.image(i)).detections) for i in range(len(drive))
    ]


def _row(label, fps, given, drive, result, seconds) -> list:
    truth = drive.mark_map()
    near = collections.Counter()
    wide, std = [], []
    for m in result.placed:
        real = min(truth.marks, key=lambda t: math.hypot(t.x - m.x, t.y - m.y))
        near[real.id] += 1
        if m.parallax >= math.radians(10.0):
            wide.append(math.hypot(real.x - m.x, real.y - m.y))
            std.append(m.std)
    return [
        label,
        fps,
        given,
        len(result.placed),
        sum(n - 1 for n in near.values()),
        100 * float(np.median(wide)) if wide else "-",
        100 * float(max(wide)) if wide else "-",
        len(result.dropped),
        100 * float(np.median([s[0] for s in std])) if std else "-",
        100 * float(np.median([s[1] for s in std])) if std else "-",
        seconds,
    ]


def _surveyed(label, fps, given, drive, seen, known, prior, ranged=False) -> list:
    t0 = time.perf_counter()
    targets = builtin_targets()
    try:
        result = survey_detections(
            [float(s) for s in drive.stamps],
            seen,
            drive.odometry,
            known,
            camera=drive.camera,
            recognized=[t.name for t in targets],
            prior=prior,
            sizes=target_sizes(targets) if ranged else None,
        )
    except ValueError as exc:
        return [label, fps, given, f"refused: {exc}"[:60], "", "", "", "", "", "", ""]
    return _row(label, fps, given, drive, result, time.perf_counter() - t0)


def _truth_sightings(drive, rng, range_noise) -> list[Sighting]:
    cam = drive.camera
    out = []
    for k, (x, y, h) in enumerate(drive.truth):
        for m in drive.mark_map().marks:
            dx, dy = m.x - x, m.y - y
            c, s = math.cos(h), math.sin(h)
            u, v = cam.project(
                np.array([[c * dx + s * dy, -s * dx + c * dy, m.height]]), height=cam.mount_height
            )[0]
            if not (np.isfinite(u) and 0 <= u < cam.width and 0 <= v < cam.height):
                continue
            rho, dz = math.hypot(dx, dy), m.height - cam.mount_height
            ranged = {}
            if range_noise:
                ranged = {
                    "range_m": rho * (1 + range_noise * rng.normal()),
                    "range_sigma_m": range_noise * rho,
                }
            bearing = math.atan2(dy, dx) - h + rng.normal(0, math.radians(0.1))
            elevation = math.atan2(dz, rho) + rng.normal(0, math.radians(0.1))
            out.append(Sighting(k, m.id, m.target, bearing, elevation, **ranged))
    return out


def main() -> None:
    single_thread()
    rows = []
    demo = simulate_drive(60.0, 15.0, seed=0)
    seen = _seen(demo)
    known = MarkMap(tuple(m for m in demo.mark_map().marks if m.id in DEMO_KNOWN))
    rows.append(_surveyed("demo", 15, "W1 G1 M1 known", demo, seen, known, None))
    for ranged, given in ((False, "start 0.3 m 5°"), (True, "start 0.3 m 5°, sizes")):
        prior = _start(demo, 0.3, 5)
        rows.append(_surveyed("demo", 15, given, demo, seen, MarkMap(()), prior, ranged))
    for fps in (5, 10, 25):
        aisle = aisle_drive(
            aisle_scene(40, 0.7, heights="coded"), AislePath(end=27.5, forward_s=40.0), fps=fps
        )
        known = MarkMap(tuple(m for m in aisle.mark_map().marks if m.id in AISLE_KNOWN))
        seen = _seen(aisle)
        for ranged in (False, True) if fps == 10 else (False,):
            given = "4 known, start 0.3 m 5°" + (", sizes" if ranged else "")
            prior = _start(aisle, 0.3, 5)
            rows.append(_surveyed("aisle", fps, given, aisle, seen, known, prior, ranged))
    equal = aisle_drive(
        aisle_scene(14, heights="equal"), AislePath(reverse_s=6.0), fps=10.0, camera_height=0.8
    )
    for noise, given in ((None, "start 0.1 m 2°, bearings"), (0.02, "start 0.1 m 2°, ranges 2 %")):
        t0 = time.perf_counter()
        result = estimate_map(
            equal.stamps,
            equal.odometry,
            _truth_sightings(equal, np.random.default_rng(3), noise),
            None,
            prior=_start(equal, 0.1, 2.0),
            camera=equal.camera,
        )
        rows.append(
            _row("aisle, truth's sightings", 10, given, equal, result, time.perf_counter() - t0)
        )
    print_table(
        "The survey on drives (errors of the marks seen with >= 10° of parallax)",
        [
            "drive",
            "fps",
            "given",
            "placed",
            "fragments",
            "median cm",
            "max cm",
            "dropped",
            "std x cm",
            "std y cm",
            "seconds",
        ],
        rows,
    )


if __name__ == "__main__":
    main()
