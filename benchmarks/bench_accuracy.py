"""Accuracy of recognition over distance, view angle, light and noise, on simulated frames.

Each built-in mark is rendered alone on its wall by ``vislandmark.synth.render_mark`` over a
sweep — distance 1 to 5.5 m in 0.5 m steps, pan -20/0/20 degrees, tilt -10/0/10 degrees,
illumination x0.25/x0.5/x1/x1.5 and noise sigma 0/1.5/3 reading levels — and recognised with
every built-in target. Per target it prints the detection rate (where the target's feature — the
region its identifier finds — spans at least 12 pixels across, and over all frames in which the
feature is in view), the false detections (a detection of a target at no true feature of it,
and not on a mark that carries it but is partly out of view) and the centre error in pixels.
Each frame's noise is seeded from its case, so runs repeat.

    python benchmarks/bench_accuracy.py [--quick] [--workers N]
"""

from __future__ import annotations

import argparse
import itertools
import zlib
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _common import print_table, single_thread

import vislandmark as vl
from vislandmark import synth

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


def sweep(quick: bool):
    distances = np.arange(1.0, 5.51, 1.5 if quick else 0.5)
    pans = (-20.0, 0.0, 20.0)
    tilts = (0.0,) if quick else (-10.0, 0.0, 10.0)
    lights = (0.25, 1.0, 1.5) if quick else (0.25, 0.5, 1.0, 1.5)
    noises = (1.5,) if quick else (0.0, 1.5, 3.0)
    return list(itertools.product(MARKS, distances, pans, tilts, lights, noises))


_RECOGNIZER = None


def _init() -> None:
    global _RECOGNIZER
    single_thread()
    _RECOGNIZER = vl.Recognizer(vl.builtin_targets())


def evaluate(case):
    """Outcome rows (target, span px, found, centre error) and false detections of one frame."""
    (mark, roll), distance, pan, tilt, light, noise = case
    seed = zlib.crc32(repr(case).encode())
    frame = synth.render_mark(
        mark,
        float(distance),
        pan=pan,
        tilt=tilt,
        roll=roll,
        illumination=light,
        noise=noise,
        seed=seed,
    )
    detections = _RECOGNIZER.recognize(frame.image).detections
    rows, false = [], []
    truths = [(f, t) for t in frame.truth for f in t.features]
    for feature, _ in truths:
        span = feature.box[2] - feature.box[0]
        mine = [d for d in detections if d.target == feature.target]
        errors = [
            np.hypot(d.center[0] - feature.center[0], d.center[1] - feature.center[1]) for d in mine
        ]
        tol = 2.0 + 0.01 * (feature.box[3] - feature.box[1])
        hit = [e for e in errors if e < tol]
        rows.append((feature.target, span, bool(hit), min(hit) if hit else np.nan))
    carried = {
        f.target
        for f in synth.MARKS[mark].features
        if abs(((f.roll - roll) + 180) % 360 - 180) <= 20
    }
    for d in detections:
        near = [
            f
            for f, _ in truths
            if f.target == d.target
            and np.hypot(d.center[0] - f.center[0], d.center[1] - f.center[1])
            < 2.0 + 0.01 * (f.box[3] - f.box[1])
        ]
        on_mark = d.target in carried and any(
            t.box[0] <= d.center[0] <= t.box[2] and t.box[1] <= d.center[1] <= t.box[3]
            for t in frame.truth
        )
        if not near and not on_mark:
            false.append(d.target)
    return rows, false


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a coarser sweep (about 1/20)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args()
    cases = sweep(args.quick)
    with ProcessPoolExecutor(args.workers, initializer=_init) as pool:
        outcomes = list(pool.map(evaluate, cases, chunksize=8))
    names = sorted(t.name for t in vl.builtin_targets())
    table = []
    for name in names:
        rows = [r for rows, _ in outcomes for r in rows if r[0] == name]
        false = sum(f.count(name) for _, f in outcomes)
        if not rows:
            table.append([name, 0, "-", "-", false, "-", "-"])
            continue
        span = np.array([r[1] for r in rows])
        hit = np.array([r[2] for r in rows])
        err = np.array([r[3] for r in rows if r[2]])
        big = span >= MIN_SPAN_PX
        rate_big = f"{100 * hit[big].mean():.1f}%" if big.any() else "-"
        table.append(
            [
                name,
                len(rows),
                rate_big,
                f"{100 * hit.mean():.1f}%",
                false,
                f"{np.median(err):.2f}" if err.size else "-",
                f"{np.percentile(err, 95):.2f}" if err.size else "-",
            ]
        )
    print_table(
        f"accuracy over {len(cases)} frames (distance 1-5.5 m, pan +-20, tilt +-10 deg, light "
        "x0.25-x1.5, noise 0-3)",
        [
            "target",
            "in view",
            f"found, span>={MIN_SPAN_PX}px",
            "found, all",
            "false",
            "centre err px median",
            "p95",
        ],
        table,
    )
    misses = [
        (c, r)
        for c, (rows, _) in zip(cases, outcomes)
        for r in rows
        if not r[2] and r[1] >= MIN_SPAN_PX
    ]
    by_condition: dict = {}
    for ((_, _), d, _, _, light, _), r in misses:
        key = (r[0], f"x{light}", f"{d:.1f} m")
        by_condition[key] = by_condition.get(key, 0) + 1
    if by_condition:
        print_table(
            "misses where the feature spans >= 12 px, by target, light and distance",
            ["target", "light", "distance", "misses"],
            [[*k, n] for k, n in sorted(by_condition.items())],
        )
    print(
        "\naim: >= 99% found where the mark spans >= 12 px, no false detection, centre error < 1 px"
    )


if __name__ == "__main__":
    main()
