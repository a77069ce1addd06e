"""Every speed benchmark in one table: the stages of recognition, and the peers on the same frames.

For the simulated lab frame at 512 x 480 and at 1280 x 1024, with one target and with every
built-in target, every row scanned, one thread: the median time of each stage (log table, edges
along the rows, matching, clustering, edges along the columns, vertical verification, decision) and
in total, with the compiled kernels (``pip install 'vislandmark[fast]'``) and with NumPy alone;
beside them, measured in the same run on the same frames, the bare pass (cv2.LUT +
central difference + threshold), OpenCV's ArUco detector and AprilTag 3 (``pupil-apriltags``,
``pip install 'vislandmark[bench]'``) with quad_decimate 1 and 2. Every detector on every
frame size takes its turn in 20 rounds of a block of calls each, so that a change in the
machine's speed falls on all of them alike and the ratios hold.

    python benchmarks/run_all.py [--runs N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

import cv2
import numpy as np
from _common import bare_pass, lab_frame, print_table, ratio, single_thread

import vislandmark as vl

STAGES = vl.recognition.recognizer.STAGES


def interleaved(jobs: dict, rounds: int) -> dict:
    """Time every job in turn, ``rounds`` times over, each turn a block of calls (after two
    untimed): ``jobs`` maps a name to (callable, calls per block). Collects per job how long
    each call took (ms) and what it returned. A change in the machine's speed (other load on a
    shared machine) then falls on every job alike, while within a block a job runs warm, as
    it does on a camera's stream of frames."""
    out = {name: [] for name in jobs}
    for _ in range(rounds):
        for name, (job, block) in jobs.items():
            job()
            job()
            for _ in range(block):
                start = time.perf_counter()
                value = job()
                out[name].append(((time.perf_counter() - start) * 1000.0, value))
    return out


def peer_jobs(frame: np.ndarray) -> dict[str, Callable[[], object]]:
    """The peer detectors on ``frame``, as jobs."""
    bare = bare_pass(vl.LogTable.thesis())
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    jobs = {"bare pass": lambda: bare(frame), "cv2.aruco": lambda: aruco.detectMarkers(frame)}
    try:
        from pupil_apriltags import Detector
    except ImportError:
        return jobs
    for decimate in (1, 2):
        detector = Detector(families="tag36h11", nthreads=1, quad_decimate=float(decimate))
        jobs[f"apriltag d={decimate}"] = lambda d=detector: d.detect(frame)
    return jobs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--runs",
        type=int,
        default=400,
        help="timed calls per figure at 512x480 (a quarter at 1280x1024)",
    )
    args = parser.parse_args()
    single_thread()
    one = [vl.builtin_target("outlet")]
    every = vl.builtin_targets()
    all_label = f"{len(every)} targets"
    engines = ["numba", "numpy"] if vl.Recognizer(one).engine == "numba" else ["numpy"]
    sizes = [(512, 480), (1280, 1024)]
    rounds = 20
    jobs, peer_names = {}, {}
    for width, height in sizes:
        frame = lab_frame(width, height)
        block = max(1, args.runs // rounds) if width == 512 else max(1, args.runs // rounds // 4)
        for engine in engines:
            for label, targets in [("1 target", one), (all_label, every)]:
                recognizer = vl.Recognizer(targets, engine=engine)
                job = lambda r=recognizer, f=frame: r.recognize(f).timings  # noqa: E731
                jobs[(width, engine, label)] = (job, block)
        peers = peer_jobs(frame)
        peer_names[width] = list(peers)
        jobs.update({(width, name): (job, block) for name, job in peers.items()})
    measured = interleaved(jobs, rounds)
    rows, peer_rows, totals = [], [], {}
    for width, height in sizes:
        for engine in engines:
            for label in ("1 target", all_label):
                timings = [t for _, t in measured[(width, engine, label)]]
                stages = {k: float(np.median([t[k] for t in timings])) for k in (*STAGES, "total")}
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
        fastest = totals[(width, engines[0], "1 target")]
        for name in peer_names[width]:
            ms = float(np.median([t for t, _ in measured[(width, name)]]))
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
        f"{ratio(totals[(512, best, all_label)], small)}; "
        f"1280x1024 / 512x480, one target: {ratio(large, small)} (pixels 5.33x)"
    )
    if len(engines) == 2:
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
    if "pupil_apriltags" in sys.modules:
        # pupil-apriltags can crash freeing its detectors at exit (pupil-labs/apriltags#46)
        sys.stdout.flush()
        os._exit(0)
