"""Every speed benchmark in one table: the stages of recognition, and the peers on the same frames.

For the simulated lab frame at 512 x 480 and at 1280 x 1024, with one target and with every
built-in target, every row scanned, one thread: the median time of each stage (log table, edges
along the rows, matching, clustering, vertical verification with its column edges, decision) and
in total, with the compiled kernels (``pip install 'vislandmark[fast]'``) and with NumPy alone;
beside them, measured in the same run on the same frames, the bare pass (cv2.LUT +
central difference + threshold), OpenCV's ArUco detector and AprilTag 3 (``pupil-apriltags``,
``pip install 'vislandmark[bench]'``) with quad_decimate 1 and 2.

    python benchmarks/run_all.py [--runs N]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np
from _common import bare_pass, lab_frame, median_ms, print_table, ratio, single_thread

import vislandmark as vl

STAGES = vl.recognizer.STAGES


def stage_medians(recognizer: vl.Recognizer, frame: np.ndarray, runs: int) -> dict[str, float]:
    """Median milliseconds per stage and in total over ``runs`` recognitions."""
    for _ in range(5):
        recognizer.recognize(frame)
    samples = [recognizer.recognize(frame).timings for _ in range(runs)]
    return {k: float(np.median([s[k] for s in samples])) for k in (*STAGES, "total")}


def peers(frame: np.ndarray, runs: int) -> dict[str, float]:
    """Median milliseconds of the peer detectors on ``frame``."""
    bare = bare_pass(vl.LogTable.thesis())
    out = {"bare pass": median_ms(lambda: bare(frame), runs)}
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    out["cv2.aruco"] = median_ms(lambda: aruco.detectMarkers(frame), runs)
    try:
        from pupil_apriltags import Detector
    except ImportError:
        return out
    for decimate in (1, 2):
        detector = Detector(families="tag36h11", nthreads=1, quad_decimate=float(decimate))
        out[f"apriltag d={decimate}"] = median_ms(lambda d=detector: d.detect(frame), runs)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=300, help="timed runs per figure")
    args = parser.parse_args()
    single_thread()
    one = [vl.builtin_target("outlet")]
    every = vl.builtin_targets()
    engines = ["numba", "numpy"] if vl.Recognizer(one).engine == "numba" else ["numpy"]
    rows, peer_rows, totals = [], [], {}
    for width, height in [(512, 480), (1280, 1024)]:
        frame = lab_frame(width, height)
        runs = args.runs if width == 512 else max(20, args.runs // 4)
        for engine in engines:
            for label, targets in [("1 target", one), (f"{len(every)} targets", every)]:
                stages = stage_medians(vl.Recognizer(targets, engine=engine), frame, runs)
                totals[(width, engine, label)] = stages["total"]
                rows.append(
                    [
                        f"{width}x{height}",
                        engine,
                        label,
                        *(stages[s] for s in STAGES),
                        stages["total"],
                    ]
                )
        times = peers(frame, runs)
        fastest = totals[(width, engines[0], "1 target")]
        for name, ms in times.items():
            peer_rows.append([f"{width}x{height}", name, ms, ratio(ms, fastest)])
    print_table(
        "recognize, median ms per stage (one thread, every row)",
        ["frame", "engine", "targets", *STAGES, "total"],
        rows,
    )
    print_table(
        f"peers on the same frames, median ms (ratio: their time / one target, {engines[0]})",
        ["frame", "detector", "ms", "vs 1 target"],
        peer_rows,
    )
    best = engines[0]
    small, large = totals[(512, best, "1 target")], totals[(1280, best, "1 target")]
    print(
        f"\n{best}: all targets / one target at 512x480: "
        f"{ratio(totals[(512, best, f'{len(every)} targets')], small)}; "
        f"1280x1024 / 512x480, one target: {ratio(large, small)} (pixels 5.33x)"
    )
    if len(engines) == 2:
        all_label = f"{len(every)} targets"
        print(
            "numpy / numba, 512x480: one target "
            f"{ratio(totals[(512, 'numpy', '1 target')], small)}, all targets "
            f"{ratio(totals[(512, 'numpy', all_label)], totals[(512, best, all_label)])}"
        )
    else:
        print("Numba is not installed: pip install 'vislandmark[fast]' for the compiled kernels")
    print(
        "aims: 512x480 one target <= 0.5 ms, >= 4x faster than cv2.aruco, within 3x of the "
        "bare pass; all targets <= 2x one; 1280x1024 <= 6x 512x480"
    )


if __name__ == "__main__":
    main()
