"""Speed of recognition: one target and all built-in targets, beside OpenCV's ArUco detector.

The simulated lab frame (512 x 480) is recognised with one target and with every built-in
target, every row scanned, and the same frame is given to ``cv2.aruco.ArucoDetector``
(DICT_4X4_50, default parameters), all in one run, one thread. Medians of many runs.

    python benchmarks/bench_recognize.py [--runs N]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np
from _common import add_engine_option, lab_frame, median_ms, print_table, ratio, single_thread

import vislandmark as vl


def stage_medians(recognizer: vl.Recognizer, frame: np.ndarray, runs: int) -> dict[str, float]:
    """Median milliseconds per stage over ``runs`` recognitions."""
    samples = [recognizer.recognize(frame).timings for _ in range(runs)]
    return {k: float(np.median([s[k] for s in samples])) for k in samples[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=300, help="timed runs per figure")
    add_engine_option(parser)
    args = parser.parse_args()
    single_thread()
    frame = lab_frame()
    one = vl.Recognizer([vl.builtin_target("outlet")], engine=args.engine)
    every = vl.Recognizer(vl.builtin_targets(), engine=args.engine)
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    t_one = median_ms(lambda: one.recognize(frame), args.runs)
    t_all = median_ms(lambda: every.recognize(frame), args.runs)
    t_aruco = median_ms(lambda: aruco.detectMarkers(frame), args.runs)
    print_table(
        f"recognize on the 512x480 lab frame, engine {one.engine}, median ms (one thread)",
        ["what", "ms", "vs aruco", "vs one target"],
        [
            ["one target (outlet)", t_one, ratio(t_one, t_aruco), "1.00x"],
            [
                f"all {len(every.targets)} built-in targets",
                t_all,
                ratio(t_all, t_aruco),
                ratio(t_all, t_one),
            ],
            ["cv2.aruco detectMarkers", t_aruco, "1.00x", ratio(t_aruco, t_one)],
        ],
    )
    for name, rec in [("one target", one), ("all targets", every)]:
        stages = stage_medians(rec, frame, args.runs)
        print_table(f"stages, {name}, median ms", list(stages), [list(stages.values())])
    print("\naim: one target <= 0.5 ms and >= 4x faster than cv2.aruco; all targets <= 2x one")


if __name__ == "__main__":
    main()
