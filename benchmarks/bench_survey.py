"""The survey's back-end on 1,000-frame simulated drives: solve time and the accuracy table.

Two drives, each rendered and recognised frame by frame (one thread), the detections
associated with the marks by the truth (:func:`vislandmark.synth.sightings.truth_sightings`,
standing in for the front-end's association), then surveyed by
:func:`vislandmark.mapping.estimate_map`:

- ``aisle``: a wall of 40 identical marks at coded heights, 27 m in 40 s, four marks known,
  no start pose;
- ``lab``: the lab shuttle (five different marks on two walls), only the start pose known.

Both drives' odometry reads 3 % long and drifts 3°/m. The accuracy table varies the bearing
noise the survey is told (the default 0.5°, and 0.05°, about twice the simulator's spread),
makes the bearings look real (0.1° of noise added, and told; and with the odometry's random
errors told as simulated rather than the defaults), turns the odometry's
calibration off (the simpler model), and for the lab takes the scale error off the odometry
(which no bearing can see without a known distance). The last table times GTSAM's Python
``CustomFactor`` against the survey's NumPy factors on the same 1,000 odometry increments.

    python benchmarks/bench_survey.py [--frames 1000] [--fps 25] [--runs 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np
from _common import print_table, ratio, single_thread

from vislandmark.apps.survey import survey
from vislandmark.mapping import estimate_map
from vislandmark.pose import MarkMap, Pose
from vislandmark.recognition import Recognizer
from vislandmark.sources import CapturedFrame
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.synth.drive import simulate_drive
from vislandmark.synth.sightings import truth_sightings
from vislandmark.targets import builtin_targets
from vislandmark.tracking.motion import SURVEY_NOISE, frame_increments, increment_covariance

AISLE_KNOWN = ("Q3", "Q4", "Q20", "Q36")

SIMULATED_ODOMETRY = {"slip": 0.005, "turn_slip": 0.005, "drift": 0.002}
"""The simulated drives' random odometry errors, a quarter to a ninth of the survey's defaults."""


def drives(frames: int, fps: float):
    """(name, drive, known map or None, prior or None)."""
    seconds = frames / fps
    aisle = aisle_drive(
        aisle_scene(40, 0.7, heights="coded"),
        AislePath(end=27.5, forward_s=seconds),
        fps=fps,
    )
    known = MarkMap(tuple(m for m in aisle.mark_map() if m.id in AISLE_KNOWN), name="known")
    lab = simulate_drive(seconds, fps)
    start = Pose(*lab.truth[0], np.diag([1e-6, 1e-6, 1e-8]))
    return [("aisle", aisle, known, None), ("lab", lab, None, start)]


def recognise(drive):
    """Per frame the detections, and the recognition time per frame (seconds)."""
    wanted = {m.target for m in drive.mark_map()}
    recognizer = Recognizer([t for t in builtin_targets() if t.name in wanted])
    recognizer.recognize(drive.image(0))
    found, times = [], []
    for i in range(len(drive)):
        image = drive.image(i)
        start = time.perf_counter()
        found.append(recognizer.recognize(image).detections)
        times.append(time.perf_counter() - start)
    return found, np.array(times)


def accuracy(result, drive) -> list:
    """The accuracy row of one survey against the drive's truth."""
    truth = drive.scene.mark_map()
    err, within, wide = [], [], []
    for m in result.placed:
        t = truth.get(m.id)
        ex, ey = m.x - t.x, m.y - t.y
        sx, sy = m.file_std
        err.append(math.hypot(ex, ey))
        within.append(abs(ex) <= 2 * sx and abs(ey) <= 2 * sy)
        if m.parallax >= math.radians(10.0):
            wide.append(err[-1])
    err, wide = np.array(err), np.array(wide)
    pose_error, _ = drive.pose_errors(result.poses, range(len(drive)))
    cal = result.calibration
    return [
        len(result.placed),
        len(result.left_out),
        len(result.outliers),
        len(wide),
        100 * float(np.median(wide)) if len(wide) else "-",
        100 * float(wide.max()) if len(wide) else "-",
        100 * float(err.max()) if len(err) else "-",
        f"{100 * np.mean(within):.0f}" if within else "-",
        100 * float(np.median(pose_error)),
        "-"
        if cal is None
        else f"{math.degrees(cal['heading_drift']):.2f}±"
        f"{math.degrees(cal['heading_drift_std']):.2f}",
        "-" if cal is None else f"{100 * cal['scale']:+.1f}±{100 * cal['scale_std']:.1f}",
    ]


def whole_survey(name, drive, known, prior) -> list:
    """One row: :func:`vislandmark.survey` timed on the drive's frames, rendered beforehand,
    started from the true start with a std of 0.3 m and 5°; errors against the nearest mark."""
    frames = [CapturedFrame(i, float(s), drive.image(i), "sim") for i, s in enumerate(drive.stamps)]
    x, y, h = drive.truth[0]
    start = Pose(x, y, h, np.diag([0.3**2, 0.3**2, math.radians(5.0) ** 2]))
    t0 = time.perf_counter()
    result = survey(frames, known, camera=drive.camera, odometry=drive.odometry, prior=start)
    elapsed = time.perf_counter() - t0
    truth = drive.scene.mark_map()
    err = [min(math.hypot(m.x - t.x, m.y - t.y) for t in truth.marks) for m in result.placed]
    return [
        name,
        len(drive),
        elapsed,
        len(result.placed),
        sum(m.known for m in result.marks),
        100 * float(np.median(err)) if err else "-",
        100 * float(max(err)) if err else "-",
    ]


def variants(name, drive, sightings):
    """(label, odometry, sightings, keyword arguments) of the accuracy table."""
    stamps, d, dturn = frame_increments(drive.stamps, drive.odometry)
    rng = np.random.default_rng(1)
    noisy = [
        dataclasses.replace(s, bearing=s.bearing + rng.normal(0, math.radians(0.1)))
        for s in sightings
    ]
    rows = [
        ("sigma 0.5° (default)", drive.odometry, sightings, {}),
        ("sigma 0.05°", drive.odometry, sightings, {"sigma": math.radians(0.05)}),
        ("noise 0.1°, sigma 0.1°", drive.odometry, noisy, {"sigma": math.radians(0.1)}),
        (
            "noise 0.1°, sigma 0.1°, odometry noise as simulated",
            drive.odometry,
            noisy,
            {"sigma": math.radians(0.1), **SIMULATED_ODOMETRY},
        ),
        ("no calibration, sigma 0.5°", drive.odometry, sightings, {"calibrate": False}),
        (
            "no calibration, sigma 0.05°",
            drive.odometry,
            sightings,
            {"calibrate": False, "sigma": math.radians(0.05)},
        ),
    ]
    if name == "lab":
        rows.append(("odometry scale right", np.column_stack([d / 1.03, dturn]), sightings, {}))
    return rows


def factor_timing(drive, runs: int) -> list[list]:
    """Linearising 1,000 odometry increments: GTSAM CustomFactor against the NumPy factors."""
    import gtsam

    from vislandmark.mapping.factors import CALIBRATION_KEY, OdometryFactors, State, pose_key
    from vislandmark.tracking.motion import relative_motion

    stamps, d, dturn = frame_increments(drive.stamps, drive.odometry)
    k = min(len(d), 1000)
    d, dturn = d[:k], dturn[:k]
    cov = increment_covariance(d, dturn, SURVEY_NOISE)
    values = gtsam.Values()
    poses = np.vstack([np.zeros(3), np.cumsum(np.column_stack([d, 0 * d, dturn]), axis=0)])
    for i, p in enumerate(poses):
        values.insert(pose_key(i), gtsam.Pose2(*p))
    values.insert(CALIBRATION_KEY, np.zeros(2))
    numpy_factors = OdometryFactors(0, d, dturn, cov, True)
    graph = gtsam.NonlinearFactorGraph()
    for i in range(k):
        noise = gtsam.noiseModel.Gaussian.Covariance(cov[i])

        def error(this, vals, jacobians, i=i):
            a, b = vals.atPose2(this.keys()[0]), vals.atPose2(this.keys()[1])
            cal = vals.atVector(this.keys()[2])
            rel = a.between(b)
            pred, jac = relative_motion(d[i : i + 1], dturn[i : i + 1], cal[0], cal[1])
            e = np.array([rel.x(), rel.y(), rel.theta()]) - pred[0]
            if jacobians is not None:
                c, s = math.cos(rel.theta()), math.sin(rel.theta())
                jacobians[0] = np.array([[-1.0, 0, rel.y()], [0, -1, -rel.x()], [0, 0, -1]])
                jacobians[1] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
                jacobians[2] = -jac[0]
            return e

        graph.add(gtsam.CustomFactor(noise, [pose_key(i), pose_key(i + 1), CALIBRATION_KEY], error))
    graph.add(
        gtsam.PriorFactorPose2(pose_key(0), gtsam.Pose2(0, 0, 0), gtsam.noiseModel.Unit.Create(3))
    )
    graph.add(
        gtsam.PriorFactorVector(
            CALIBRATION_KEY, np.zeros(2), gtsam.noiseModel.Diagonal.Sigmas(np.array([0.1, 0.05]))
        )
    )

    def best(fn):
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
        return 1000 * float(np.median(times))

    state = State(values, 0, [], [], True)
    custom = best(lambda: graph.linearize(values))
    ours = best(lambda: numpy_factors.linearize(state))
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, values)
    step = best(optimizer.iterate)
    return [
        [f"{k} increments: CustomFactor, graph.linearize", custom, "1.00x"],
        [f"{k} increments: NumPy OdometryFactors.linearize", ours, ratio(ours, custom)],
        [
            f"{k} increments: CustomFactor, one LevenbergMarquardtOptimizer.iterate",
            step,
            ratio(step, custom),
        ],
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000, help="frames per drive")
    parser.add_argument("--fps", type=float, default=25.0, help="frames per second")
    parser.add_argument("--runs", type=int, default=3, help="timed solves (median)")
    args = parser.parse_args()
    single_thread()
    timing, table = [], []
    for name, drive, known, prior in drives(args.frames, args.fps):
        found, rec_times = recognise(drive)
        sightings = truth_sightings(drive, found)
        kwargs = {"prior": prior, "camera": drive.camera}
        solve = []
        for _ in range(args.runs):
            start = time.perf_counter()
            result = estimate_map(drive.stamps, drive.odometry, sightings, known, **kwargs)
            solve.append(time.perf_counter() - start)
        solve_s, rec_s = float(np.median(solve)), float(rec_times.sum())
        timing.append(
            [
                name,
                len(drive),
                len(sightings),
                1000 * float(np.median(rec_times)),
                rec_s,
                solve_s,
                rec_s + solve_s,
                ratio(solve_s, rec_s),
                result.iterations,
            ]
        )
        for label, odometry, used, extra in variants(name, drive, sightings):
            result = estimate_map(drive.stamps, odometry, used, known, **{**kwargs, **extra})
            table.append([name, label, *accuracy(result, drive)])
    print_table(
        "survey of a drive, one core (the association is the truth's and is not timed)",
        [
            "drive",
            "frames",
            "sightings",
            "recognize ms/frame",
            "recognize s",
            "solve s",
            "survey s",
            "solve / recognize",
            "LM iterations",
        ],
        timing,
    )
    print_table(
        "marks placed against the truth (cm; 2 sigma: both axes within twice the file's std)",
        [
            "drive",
            "survey",
            "placed",
            "left out",
            "outliers",
            ">=10°",
            "median",
            "max",
            "max all",
            "2 sigma %",
            "pose median",
            "drift °/m",
            "scale %",
        ],
        table,
    )
    print_table(
        "the whole survey, one core: vislandmark.survey on the rendered frames (recognition, "
        "following, the known marks joined, the solves), from a start of 0.3 m, 5°",
        ["drive", "frames", "survey s", "placed", "known seen", "median cm", "max cm"],
        [whole_survey(*d) for d in drives(args.frames, args.fps)],
    )
    print_table(
        "linearising the odometry, median ms (ratio to CustomFactor's linearize)",
        ["what", "ms", "ratio"],
        factor_timing(drives(min(args.frames, 1000), args.fps)[1][1], args.runs),
    )
    print(
        "\naims: marks seen from >= 10° within 5 cm, median <= 2 cm; every written mark within "
        "15 cm of a real one; >= 90 % within 2 sigma; <= 5 s for 1,000 frames, recognition "
        "included"
    )


if __name__ == "__main__":
    main()
