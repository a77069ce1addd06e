"""How well ``teach`` does: each mark taught at 3 m, its target swept over distance, light and roll.

Every built-in mark of the simulator and the two marks drawn by ``tests/test_teach_marks.py``
(not in the simulator's catalogue) is taught from one frame at 3 m, the box 3 px beyond the
mark. The taught target is then run on the mark at 1-5 m (every 0.5 m), light x0.3, x0.6 and
x1, roll -10, -5, 0, +5 and +10 degrees; on 100 clutter frames of the simulator
(``vislandmark.teach.clutter_frames``, other seeds than teach's own); and on every other mark
at 3 m. Per mark it prints:

- the narrowest gap between two neighbouring edges of the taught horizontal identifier at
  3 m and at 5 m (``Teaching.feature_px``), and the distance up to which it spans 12 px;
- found: frames with a detection whose centre lies within the mark's half-width and
  half-height of the mark's centre, over all frames and over those where that gap spans at
  least 12 px, and the distances of the frames missed;
- the centre error: the largest distance from such a detection's centre to the mark's centre
  (the centre of its box), pixels, at roll 0 and at roll +-5/+-10;
- false detections on the 100 clutter frames, and the other marks it fires on.

    python benchmarks/bench_teach.py [--marks gray-squares,outlet] [--quick]
    python benchmarks/bench_teach.py --near-miss [--quick]

``--quick`` sweeps the test's 30 frames (1-5 m every 1 m, light x0.3 and x1, roll -10, 0, +10).

``--near-miss`` teaches the four-square gray pattern (``gray-squares``) from one frame at 3 m and
sweeps it over 1.5-4.5 m, pan -10/0/+10 degrees, tilt -5/0/+5 degrees and light x0.5/x1 (126
frames), then over 240 frames of its near-misses, drawn only here (``tests/near_miss.py``): the
pattern inverted (120) and with an extra dark square beside its top row (60) or its bottom row
(60), at 1.5-5 m, pan -10/0/+10, tilt -5..5, light x0.35-x1.2. It prints the share found, the
false detections per near-miss, and teach's notes on the near-misses it does not reject
(``--quick``: the test's 24 + 24 frames).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from _common import print_table

import vislandmark as vl
from vislandmark.teach import clutter_frames, teach

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import near_miss  # noqa: E402
from test_teach_marks import BUILT_IN, DRAWN, box_round, render  # noqa: E402

MIN_FEATURE_PX = 12


def sweep(quick: bool) -> list[tuple[float, float, float]]:
    if quick:
        return [(d, k, r) for d in (1, 2, 3, 4, 5) for k in (0.3, 1.0) for r in (-10, 0, 10)]
    distances = np.arange(1.0, 5.01, 0.5)
    return [
        (float(d), k, r) for d in distances for k in (0.3, 0.6, 1.0) for r in (-10, -5, 0, 5, 10)
    ]


def measure(mark: str, frames, clutter, others) -> dict:
    """Teach ``mark`` at 3 m and run the target on the sweep, the clutter and the other marks."""
    image, truth = render(mark, 3.0)
    teaching = teach([(image, box_round(truth))], f"taught-{mark}")
    recognizer = vl.Recognizer([teaching.target])
    feature_3m = teaching.feature_px
    missed = []
    found = resolved = resolved_n = 0
    err_level, err_rolled = [], []
    for i, (distance, light, roll) in enumerate(frames):
        frame, t = render(mark, distance, light, roll, seed=i + 1)
        centre = ((t[0] + t[2]) / 2, (t[1] + t[3]) / 2)
        near = [
            d
            for d in recognizer.recognize(frame).detections
            if abs(d.center[0] - centre[0]) < (t[2] - t[0]) / 2
            and abs(d.center[1] - centre[1]) < (t[3] - t[1]) / 2
        ]
        big = feature_3m * 3.0 / distance >= MIN_FEATURE_PX
        resolved_n += big
        if near:
            found += 1
            resolved += big
            e = min(math.hypot(d.center[0] - centre[0], d.center[1] - centre[1]) for d in near)
            (err_level if roll == 0 else err_rolled).append(e)
        else:
            missed.append(distance)
    false = sum(len(recognizer.recognize(f).detections) for f in clutter)
    fires = [o for o, img in others.items() if o != mark and recognizer.recognize(img).detections]
    reach = 3.0 * feature_3m / MIN_FEATURE_PX
    return {
        "mark": mark,
        "edges": len(teaching.target.horizontal[0].edges),
        "found": f"{found}/{len(frames)}",
        f"found (feature >= {MIN_FEATURE_PX} px)": f"{resolved}/{resolved_n}",
        "feature px at 3 m / 5 m": f"{feature_3m:.1f} / {feature_3m * 3 / 5:.1f}",
        f">= {MIN_FEATURE_PX} px up to": f"{reach:.1f} m",
        "centre err roll 0": f"{max(err_level):.2f}" if err_level else "-",
        "rolled": f"{max(err_rolled):.2f}" if err_rolled else "-",
        "clutter false": false,
        "fires on": ", ".join(fires) or "-",
        "missed at (m)": " ".join(f"{d:g}" for d in sorted(set(missed))) or "-",
    }


def near_misses(quick: bool) -> None:
    """Teach the four-square pattern, sweep it and its near-misses, print the table."""
    image, truth = near_miss.render(near_miss.PATTERN, 3.0)
    teaching = teach([(image, box_round(truth))], "taught-squares")
    recognizer = vl.Recognizer([teaching.target])
    sweep = near_miss.found_sweep(quick)
    found = 0
    for i, view in enumerate(sweep):
        frame, box = near_miss.render(near_miss.PATTERN, *view, seed=i + 1)
        found += bool(near_miss.near(recognizer.recognize(frame).detections, box))
    false = dict.fromkeys(near_miss.NEAR_MISSES, 0)
    frames = dict.fromkeys(near_miss.NEAR_MISSES, 0)
    with near_miss.near_misses_drawable():
        for i, (mark, *view) in enumerate(near_miss.near_miss_sweep(quick)):
            frame, _ = near_miss.render(mark, *view, seed=i + 1)
            frames[mark] += 1
            false[mark] += len(recognizer.recognize(frame).detections)
    rows = [["gray-squares (found)", len(sweep), f"{found} ({100 * found / len(sweep):.1f} %)"]]
    rows += [[m, frames[m], f"{false[m]} false"] for m in near_miss.NEAR_MISSES]
    rows.append(["near-misses together", sum(frames.values()), f"{sum(false.values())} false"])
    edges = teaching.target.horizontal[0].edges
    title = (
        f"teach the four-square pattern at 3 m: a horizontal identifier of {len(edges)} edges; "
        "its sweep and its near-misses"
    )
    print_table(title, ["frames", "n", "result"], rows)
    for note in teaching.unrejected:
        print(f"note: {note}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--marks", help="comma-separated marks (default: all)")
    parser.add_argument("--quick", action="store_true", help="the test's 30-frame sweep")
    parser.add_argument(
        "--near-miss", action="store_true", help="the four-square pattern against near-misses"
    )
    args = parser.parse_args()
    if args.near_miss:
        near_misses(args.quick)
        return
    marks = BUILT_IN + sorted(DRAWN)
    chosen = args.marks.split(",") if args.marks else marks
    unknown = set(chosen) - set(marks)
    if unknown:
        parser.error(f"--marks: no such mark {sorted(unknown)}; choose from {marks}")
    clutter = clutter_frames(100, start=500)
    others = {m: render(m, 3.0)[0] for m in marks}
    rows = [measure(m, sweep(args.quick), clutter, others) for m in chosen]
    header = list(rows[0])
    title = f"teach at 3 m, {len(sweep(args.quick))} frames per mark, 100 clutter frames"
    print_table(title, header, [[r[h] for h in header] for r in rows])


if __name__ == "__main__":
    main()
