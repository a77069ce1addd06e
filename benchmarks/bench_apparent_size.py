"""The range from a mark's apparent height, and locate from two marks of known size, on
simulated frames.

Every built-in mark but the blackboard is drawn alone on a plain wall at 1-5 m, at bearings
-10, 0 and +10 degrees (the camera panned), with three sensor-noise seeds, and recognised with
every built-in target; each detection of the mark's own target gives a range from its extent
and its target's ``size`` (``vislandmark.pose.apparent.apparent_ranges``). The first table:
by distance and bearing, the median and p90 relative range error and the share within 3
stated sigma. The second: two marks 0.2 x the distance left and right of the axis (a
Wang card and a machine label, an outlet and a Wang card, a Wang card and a switch plate),
located from one frame by ``locate(..., sizes=)``; the median and largest position error as a
percentage of the range.

    python benchmarks/bench_apparent_size.py
"""

from __future__ import annotations

import math

import numpy as np
from _common import print_table, single_thread

import vislandmark as vl
from vislandmark import synth
from vislandmark.pose.apparent import apparent_ranges, detection_extents
from vislandmark.tracking.sightings import target_sizes

MARKS = (
    ("gray-squares", 0.0),
    ("gray-squares", -90.0),
    ("switch-plate", 0.0),
    ("outlet", 0.0),
    ("machine-label", 0.0),
    ("wang-two-bar", 0.0),
)
DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0)
BEARINGS = (-10.0, 0.0, 10.0)
SEEDS = (1, 2, 3)
PAIRS = (
    ("wang-two-bar", "machine-label"),
    ("outlet", "wang-two-bar"),
    ("wang-two-bar", "switch-plate"),
)


def range_errors(recognizer, sizes, distance: float, bearing: float):
    """Relative errors and errors in stated sigmas of every mark's range at one place."""
    errors, normalised = [], []
    camera = vl.Camera.thesis(pan=math.radians(-bearing))
    for (mark, roll), seed in ((m, s) for m in MARKS for s in SEEDS):
        frame = synth.render_mark(mark, distance, roll=roll, pan=-bearing, seed=seed)
        own = {f.target for t in frame.truth for f in t.features}
        dets = [d for d in recognizer.recognize(frame.image).detections if d.target in own]
        if not dets:
            continue
        extents, lines = detection_extents(dets)
        found = apparent_ranges(extents, [sizes[d.target] for d in dets], camera, whole_lines=lines)
        errors += list(np.abs(found.range - distance) / distance)
        normalised += list(np.abs(found.range - distance) / found.sigma)
    return np.array(errors), np.array(normalised)


def locate_error(recognizer, sizes, pair, distance: float, seed: int) -> float:
    """Position error of locate from two marks, percent of the range; NaN without a fix."""
    half = 0.2 * distance
    marks = (
        synth.MarkInstance(pair[0], (distance, half, 1.0), 180.0, id="L"),
        synth.MarkInstance(pair[1], (distance, -half, 1.0), 180.0, id="R"),
    )
    wall = synth.Wall((distance, 0.0, 1.0), 180.0, 20.0, 6.0, 0.22)
    scene = synth.Scene(walls=(wall,), marks=marks, floor=None)
    frame = synth.render(scene, synth.Viewpoint(0.0, 0.0, 0.0, 1.0, 0.0, 0.0), seed=seed)
    detections = recognizer.recognize(frame.image).detections
    location = vl.locate(detections, vl.Camera.thesis(), scene.mark_map(), sizes=sizes)
    if location.pose is None:
        return math.nan
    return 100 * math.hypot(location.pose.x, location.pose.y) / math.hypot(distance, half)


def main() -> None:
    single_thread()
    recognizer = vl.Recognizer(vl.builtin_targets(), engine="numpy")
    sizes = target_sizes(vl.builtin_targets())
    rows = []
    for distance in DISTANCES:
        for bearing in BEARINGS:
            errors, normalised = range_errors(recognizer, sizes, distance, bearing)
            rows.append(
                [
                    f"{distance:g}",
                    f"{bearing:+g}",
                    len(errors),
                    f"{100 * np.median(errors):.2f}",
                    f"{100 * np.percentile(errors, 90):.2f}",
                    f"{100 * np.mean(normalised <= 3):.1f}",
                ]
            )
    print_table(
        "range from the apparent height (every built-in mark but the blackboard)",
        ["distance m", "bearing °", "ranges", "median %", "p90 %", "within 3 sigma %"],
        rows,
    )
    rows = []
    for pair in PAIRS:
        for distance in (1.5, 2.5, 3.5, 4.5):
            errors = np.array([locate_error(recognizer, sizes, pair, distance, s) for s in SEEDS])
            fixed = errors[np.isfinite(errors)]
            rows.append(
                [
                    " + ".join(pair),
                    f"{distance:g}",
                    f"{len(fixed)}/{len(errors)}",
                    f"{np.median(fixed):.1f}" if len(fixed) else "-",
                    f"{np.max(fixed):.1f}" if len(fixed) else "-",
                ]
            )
    print_table(
        "locate from two marks of known size, 0.2 x distance either side",
        ["marks", "distance m", "fixes", "median error % of range", "largest %"],
        rows,
    )


if __name__ == "__main__":
    main()
