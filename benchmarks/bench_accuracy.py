"""Accuracy of recognition over roll, view angle and motion blur, on simulated frames.

Each built-in mark is drawn alone on a plain wall in front of the thesis camera and recognised
with every built-in target, in three sweeps (light x0.3/x0.6/x1.2, sensor noise 1.5 levels):

- ``roll``: the mark turned in its plane by 0, ±5, ±10, ±15, ±20 degrees, at 1.5-4.5 m;
- ``pan``: the mark seen from -45 to 45 degrees to its left or right (the wall turned about the
  vertical) and from 15 degrees below or above (the camera tilted up or down at a mark raised or
  lowered to stay in the middle of the frame), at 2 and 3.5 m;
- ``blur``: horizontal motion blur of 0, 4 and 8 pixels (8 px: a vehicle turning at 30°/s with a
  1/60 s exposure, the thesis camera spanning 512 px across 30.8°), at 2-4 m.

Per target it prints the found rate where the target's feature spans at least 12 pixels across
(its own width, the roll undone), a find being a detection whose centre lies on the feature,
by roll, by view angle and by blur; the false detections (a detection of a target at no true
feature of it, and not on a mark that carries it but partly out of view); and the error of the
detection's centre against the mark's true reference point (the projected centre of the mark;
for ``blackboard-corner``, the board's top-left corner), in pixels. Each frame's noise is seeded
from its case, so runs repeat.

    python benchmarks/bench_accuracy.py [--parts roll,pan,blur] [--workers N]
"""

from __future__ import annotations

import argparse
import itertools
import math
import zlib
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _common import print_table, single_thread

import vislandmark as vl
from vislandmark import synth
from vislandmark.synth.geometry import camera_pose
from vislandmark.synth.truth import mark_truth

MARKS = [
    ("gray-squares", 0.0),
    ("gray-squares", -90.0),
    ("switch-plate", 0.0),
    ("outlet", 0.0),
    ("machine-label", 0.0),
    ("blackboard", 0.0),
    ("wang-two-bar", 0.0),
]
MIN_SPAN_PX = 12
LIGHTS = (0.3, 0.6, 1.2)
NOISE = 1.5
ROLLS = (-20.0, -15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0, 20.0)
PANS = (-45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0)
TILTS = (-15.0, 0.0, 15.0)
BLURS = (0.0, 4.0, 8.0)
PARTS = ("roll", "pan", "blur")


def sweep(parts) -> list[tuple]:
    """Cases (part, (mark, base roll), distance, roll, pan, tilt, light, blur)."""
    cases = []
    for mark in MARKS:
        if "roll" in parts:
            for d, roll, light in itertools.product((1.5, 2.5, 3.5, 4.5), ROLLS, LIGHTS):
                cases.append(("roll", mark, d, roll, 0.0, 0.0, light, 0.0))
        if "pan" in parts:
            for d, pan, tilt, light in itertools.product((2.0, 3.5), PANS, TILTS, LIGHTS[::2]):
                cases.append(("pan", mark, d, 0.0, pan, tilt, light, 0.0))
        if "blur" in parts:
            for d, blur, light in itertools.product((2.0, 3.0, 4.0), BLURS, LIGHTS):
                cases.append(("blur", mark, d, 0.0, 0.0, 0.0, light, blur))
    return cases


_RECOGNIZER = None


def _init() -> None:
    global _RECOGNIZER
    single_thread()
    _RECOGNIZER = vl.Recognizer(vl.builtin_targets())


def scene_of(case, extra_roll: bool = True) -> tuple[synth.Scene, synth.Viewpoint]:
    """The scene and viewpoint of one case: the mark ``distance`` ahead, mid-frame.

    With ``extra_roll`` False the mark keeps only its base roll (the case's roll undone).
    """
    _, (mark, base), distance, roll, pan, tilt, _, _ = case
    height = 1.0 + distance * math.tan(math.radians(tilt))
    facing = 180.0 + pan
    turned = base + roll if extra_roll else base
    scene = synth.Scene(
        walls=(synth.Wall((distance, 0.0, height), facing, 20.0, 8.0, synth.MARKS[mark].wall),),
        marks=(synth.MarkInstance(mark, (distance, 0.0, height), facing, turned),),
        floor=None,
    )
    return scene, synth.Viewpoint(0.0, 0.0, 0.0, 1.0, 0.0, math.radians(tilt))


def frame_of(case) -> synth.Frame:
    """The rendered frame of one case."""
    seed = zlib.crc32(repr(case).encode())
    light, blur = case[6], case[7]
    scene, view = scene_of(case)
    kwargs = {"blur_px": blur} if blur else {}
    return synth.render(scene, view, illumination=light, noise=NOISE, seed=seed, **kwargs)


def widths(case) -> dict[str, float]:
    """Each feature's own width, pixels: its box's width with the case's roll undone.

    A rolled feature's axis-aligned box is wider than the feature (w·cos θ + h·sin θ), so the
    box would count a feature too narrow to read as wide enough, more so the more it is rolled.
    """
    scene, view = scene_of(case, extra_roll=False)
    rot, origin = camera_pose(view)
    level = mark_truth(scene.marks[0], rot, origin, view.camera, view)
    return {} if level is None else {f.target: f.box[2] - f.box[0] for f in level.features}


def tolerance(width: float) -> float:
    """How far a detection's centre may lie from a feature and still find it, pixels."""
    return 2.0 + 0.1 * width


def on_feature(center, feature: synth.FeatureTruth, width: float) -> bool:
    """Whether ``center`` lies on the feature: in its box (rolled: the box of its turned
    corners) or at its true point, within :func:`tolerance`.

    The anchor is a point of the axis-aligned extent: for a mark whose finds are not symmetric
    about its true point, a roll of θ moves the anchor from that point by about the extent's
    size times θ. That is an error of the centre (reported as such), not a miss.
    """
    tol = tolerance(width)
    x0, y0, x1, y1 = feature.box
    px, py = feature.point
    x0, x1 = min(x0, px) - tol, max(x1, px) + tol
    y0, y1 = min(y0, py) - tol, max(y1, py) + tol
    return x0 <= center[0] <= x1 and y0 <= center[1] <= y1


def evaluate(case):
    """Outcome rows (target, width px, found, centre error) and false detections of one frame.

    The width is the feature's own (:func:`widths`); a feature partly out of the frame has no
    truth and is not counted.
    """
    frame = frame_of(case)
    detections = _RECOGNIZER.recognize(frame.image).detections
    own = widths(case)
    rows, false = [], []
    truths = [(f, own.get(f.target, f.box[2] - f.box[0])) for t in frame.truth for f in t.features]
    for feature, width in truths:
        errors = [
            math.hypot(d.center[0] - feature.point[0], d.center[1] - feature.point[1])
            for d in detections
            if d.target == feature.target and on_feature(d.center, feature, width)
        ]
        rows.append((feature.target, width, bool(errors), min(errors) if errors else np.nan))
    base = case[1][1] + case[3]
    carried = {
        f.target
        for f in synth.MARKS[case[1][0]].features
        if abs(((f.roll - base) + 180) % 360 - 180) <= 20
    }
    for d in detections:
        near = any(f.target == d.target and on_feature(d.center, f, w) for f, w in truths)
        on_mark = d.target in carried and any(
            t.box[0] <= d.center[0] <= t.box[2] and t.box[1] <= d.center[1] <= t.box[3]
            for t in frame.truth
        )
        if not near and not on_mark:
            false.append(d.target)
    return rows, false


def _rate(rows) -> str:
    big = [r for r in rows if r[1] >= MIN_SPAN_PX]
    return f"{100 * np.mean([r[2] for r in big]):.1f}" if big else "-"


def by_condition(names, cases, outcomes, part, column, values, label) -> None:
    """Found rate (%) of each target for each value of one condition of one sweep."""
    table = []
    for name in names:
        row = [name]
        for value in values:
            rows = [
                r
                for c, (rs, _) in zip(cases, outcomes)
                if c[0] == part and c[column] == value
                for r in rs
                if r[0] == name
            ]
            row.append(_rate(rows))
        table.append(row)
    false = [
        sum(len(f) for c, (_, f) in zip(cases, outcomes) if c[0] == part and c[column] == v)
        for v in values
    ]
    table.append(["false detections", *false])
    print_table(
        f"found %, feature >= {MIN_SPAN_PX} px, by {label}",
        ["target", *[f"{v:g}" for v in values]],
        table,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument(
        "--parts", default=",".join(PARTS), help="sweeps to run, of roll, pan, blur (all)"
    )
    args = parser.parse_args()
    parts = [p for p in args.parts.split(",") if p]
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        parser.error(f"--parts: no such sweep {unknown}; the sweeps are {', '.join(PARTS)}")
    cases = sweep(parts)
    with ProcessPoolExecutor(args.workers, initializer=_init) as pool:
        outcomes = list(pool.map(evaluate, cases, chunksize=8))
    names = sorted(t.name for t in vl.builtin_targets())
    summary = []
    for name in names:
        rows = [r for _, (rs, _) in zip(cases, outcomes) for r in rs if r[0] == name]
        found = [r for r in rows if r[2] and r[1] >= MIN_SPAN_PX]
        err = np.array([r[3] for r in found])
        false = {
            p: sum(f.count(name) for c, (_, f) in zip(cases, outcomes) if c[0] == p) for p in parts
        }
        summary.append(
            [
                name,
                sum(r[1] >= MIN_SPAN_PX for r in rows),
                _rate(rows),
                *false.values(),
                f"{np.median(err):.2f}" if err.size else "-",
                f"{np.percentile(err, 95):.2f}" if err.size else "-",
            ]
        )
    print_table(
        f"accuracy over {len(cases)} frames (light x0.3-x1.2, noise {NOISE}; sweeps "
        f"{', '.join(parts)})",
        [
            "target",
            f"features >= {MIN_SPAN_PX} px",
            "found %",
            *[f"false, {p}" for p in parts],
            "centre err px median",
            "p95",
        ],
        summary,
    )
    if "roll" in parts:
        by_condition(names, cases, outcomes, "roll", 3, ROLLS, "roll (deg)")
    if "pan" in parts:
        by_condition(names, cases, outcomes, "pan", 4, PANS, "view angle left/right (deg)")
        by_condition(names, cases, outcomes, "pan", 5, TILTS, "view angle below/above (deg)")
    if "blur" in parts:
        by_condition(names, cases, outcomes, "blur", 7, BLURS, "motion blur (px)")
    print(
        "\naims: >= 97% found at |roll| <= 10 deg, >= 90% at 15 deg, >= 90% with 8 px blur; centre"
        " error median <= 0.5 px, p95 <= 1.5 px"
    )


if __name__ == "__main__":
    main()
