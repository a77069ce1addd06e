"""track on simulated drives: frames per second and its parts, and the error table per drive.

The drives, each rendered once and recognised with the map's targets:

- ``lab``: the lab shuttle, five different marks (``simulate_drive``, 60 s at 15 frames/s);
- ``aisle coded`` / ``aisle equal``: 14 identical marks 0.7 m apart along a wall, at coded
  heights or all at one, 16 s east and 6 s back (the reverse leg);
- ``aisle gap``: coded heights with a metre without marks, 22 s east;
- ``aisle distractor``: coded heights with a card of another target, off the map, beside Q4.

Each is tracked without a start and from the true start given as a prior (0.1 m, 2°; the lab
0.5 m, 10°). Per drive: the frames claimed and ambiguous, the first claim, the median and p95
error of the claimed poses, the share inside their 95 % ellipse (NEES), how many lie beyond
3 sigma (chi-square 99.7 %) and how many detections were used as another mark than the one
they are (a detection's mark is the truth mark whose projection is nearest its centre).

The speed table: ``track`` over the coded aisle recorded as a raw MCAP bag, on one core,
decoding, recognition, association and filter together, against its parts (the bag read
alone, the recognizer alone, the tracker alone per frame: median, p99, max), the association
of the frames with three detections, and the tracker with 1,000 more marks on its map.

    python benchmarks/bench_track.py [--lab-duration 60] [--out DIR]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time

import numpy as np
from _common import print_table, ratio, single_thread

from vislandmark.apps.recording import record_drive
from vislandmark.apps.track import map_recognizer, track
from vislandmark.pose import Mark, MarkMap, Pose
from vislandmark.pose.index import MarkIndex
from vislandmark.sources.bags import BagSource, read_odometry
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.synth.drive import simulate_drive
from vislandmark.tracking import Tracker
from vislandmark.tracking.association import AssociationModel, joint_associations
from vislandmark.tracking.sightings import Sightings

CHI2_3_95 = 7.815
CHI2_3_997 = 14.16
TRUTH_PX = 6.0
"""A detection is of the truth mark whose projection is within this many pixels (else none)."""


def drives(lab_duration: float):
    """(name, drive, the prior's std (m, degrees)) of every drive."""
    back = AislePath(start=2.0, end=9.5, forward_s=16.0, reverse_s=6.0, back=7.0)
    aisle = [
        ("aisle coded", aisle_scene(14, heights="coded"), back),
        ("aisle equal", aisle_scene(14), back),
        ("aisle gap", aisle_scene(14, heights="coded", gap_after=5), None),
        ("aisle distractor", aisle_scene(14, heights="coded", distractor=4), back),
    ]
    out = [("lab", simulate_drive(lab_duration, 15.0), (0.5, 10.0))]
    for name, scene, path in aisle:
        path = path or AislePath(start=1.0, end=11.5, forward_s=22.0)
        out.append((name, aisle_drive(scene, path, fps=10.0, camera_height=0.8), (0.1, 2.0)))
    return out


def recognised(drive):
    """Per frame the recognizer's detections, and the frames' images."""
    recognizer = map_recognizer(drive.mark_map(), drive.camera)
    images = [drive.image(i) for i in range(len(drive))]
    return [recognizer.recognize(im).detections for im in images], images, recognizer


def true_marks(drive, found):
    """Per frame, per detection, the id of the truth mark it is (None: a false find)."""
    out = []
    for i, dets in enumerate(found):
        truth = drive.truth_detections(i)
        ids = []
        for d in dets:
            near = [
                (math.hypot(d.center[0] - t.center[0], d.center[1] - t.center[1]), t.mark)
                for t in truth
                if t.target == d.target
            ]
            best = min(near, default=(math.inf, None))
            ids.append(best[1] if best[0] <= TRUTH_PX else None)
        out.append(ids)
    return out


def run(drive, found, recognizer, prior, mark_map=None):
    """The records and each step's time (seconds)."""
    tracker = Tracker(
        drive.mark_map() if mark_map is None else mark_map,
        drive.camera,
        odometry=drive.odometry,
        prior=prior,
        recognized=[t.name for t in recognizer.targets],
    )
    records, times = [], []
    for i, d in enumerate(found):
        t0 = time.perf_counter()
        records.append(tracker.step(d, drive.stamps[i], frame=i))
        times.append(time.perf_counter() - t0)
    return records, np.array(times)


def row(name, start, drive, records, ids):
    claimed = [r for r in records if r.pose is not None]
    err, nees = [], []
    for r in claimed:
        e = r.pose.vector - drive.truth[r.frame]
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        err.append(math.hypot(e[0], e[1]))
        nees.append(float(e @ np.linalg.solve(r.pose.covariance, e)))
    err, nees = np.array(err), np.array(nees)
    wrong = sum(
        m is not None and ids[r.frame][i] is not None and m.id != ids[r.frame][i]
        for r in records
        for i, m in enumerate(r.marks)
    )
    first = claimed[0].stamp - records[0].stamp if claimed else None
    return [
        name,
        start,
        len(records),
        len(claimed),
        sum(r.state == "ambiguous" for r in records),
        "-" if first is None else f"{first:.1f}",
        f"{np.median(err) * 100:.2f}" if len(err) else "-",
        f"{np.percentile(err, 95) * 100:.2f}" if len(err) else "-",
        f"{np.mean(nees <= CHI2_3_95) * 100:.1f}" if len(err) else "-",
        int(np.sum(nees > CHI2_3_997)),
        wrong,
    ]


def association_ms(drive, found, records, recognizer) -> float:
    """Median time of the joint association of the claimed frames with three detections."""
    index = MarkIndex(drive.mark_map())
    names = frozenset(t.name for t in recognizer.targets)
    model = AssociationModel()
    times = []
    for r in records:
        if r.pose is None or len(found[r.frame]) != 3:
            continue
        s = Sightings.from_detections(found[r.frame], drive.camera)
        mean, cov = r.pose.vector, r.pose.covariance
        t0 = time.perf_counter()
        joint_associations(s, index, mean, cov, drive.camera, model, names)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3) if times else math.nan


def far_marks(mark_map: MarkMap, count: int = 1000) -> MarkMap:
    """The map with ``count`` more marks of its first target, far from its own."""
    target = mark_map.marks[0].target
    far = tuple(
        Mark(f"F{i}", target, 200.0 + 0.7 * (i % 40), 50.0 + 3.0 * (i // 40), 1.1)
        for i in range(count)
    )
    return MarkMap(mark_map.marks + far)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lab-duration", type=float, default=60.0, help="seconds")
    parser.add_argument("--out", help="folder for the bag (default: a temporary one)")
    args = parser.parse_args()
    single_thread()
    out = args.out or tempfile.mkdtemp(prefix="bench_track_")
    print("rendering and recognising the drives ...", flush=True)
    rows, prepared = [], {}
    for name, drive, (std_xy, std_deg) in drives(args.lab_duration):
        found, images, recognizer = recognised(drive)
        ids = true_marks(drive, found)
        prepared[name] = (drive, found, images, recognizer)
        x, y, h = drive.truth[0]
        prior = Pose(x, y, h, np.diag([std_xy**2, std_xy**2, math.radians(std_deg) ** 2]))
        for start, p in (("none", None), (f"{std_xy:g} m, {std_deg:g}°", prior)):
            records, _ = run(drive, found, recognizer, p)
            rows.append(row(name, start, drive, records, ids))
    print_table(
        "per drive: the claimed poses against the truth",
        [
            "drive",
            "start",
            "frames",
            "claimed",
            "ambiguous",
            "first s",
            "median cm",
            "p95 cm",
            "NEES95 %",
            "> 3 sigma",
            "wrong ids",
        ],
        rows,
    )

    drive, found, images, recognizer = prepared["aisle coded"]
    path = os.path.join(out, "aisle")
    record_drive(drive, path, "mcap")
    odometry = read_odometry(path)
    list(track(path, drive.mark_map(), camera=drive.camera, odometry=odometry))  # warm up
    t0 = time.perf_counter()
    records = list(track(path, drive.mark_map(), camera=drive.camera, odometry=odometry))
    end_to_end = time.perf_counter() - t0
    t0 = time.perf_counter()
    frames = [f.image for f in BagSource(path)]
    decode = time.perf_counter() - t0
    t0 = time.perf_counter()
    for im in frames:
        recognizer.recognize(im)
    recognise = time.perf_counter() - t0
    x, y, h = drive.truth[0]
    prior = Pose(x, y, h, np.diag([0.01, 0.01, math.radians(2) ** 2]))
    _, small = run(drive, found, recognizer, prior)
    _, big = run(drive, found, recognizer, prior, far_marks(drive.mark_map()))
    _, cold = run(drive, found, recognizer, None)
    n = len(frames)
    speed = [
        ["track, end to end (bag read, recognition, tracker)", f"{n / end_to_end:.0f}", "", ""],
        ["the bag read alone", f"{n / decode:.0f}", "", ""],
        ["the recognizer alone", f"{n / recognise:.0f}", "", ""],
        [
            "the tracker alone, from the start (ms/frame median, p99, max)",
            f"{n / small.sum():.0f}",
            f"{np.median(small) * 1e3:.2f} / {np.percentile(small, 99) * 1e3:.2f}",
            f"{small.max() * 1e3:.1f}",
        ],
        [
            "the tracker alone, without a start",
            f"{n / cold.sum():.0f}",
            f"{np.median(cold) * 1e3:.2f} / {np.percentile(cold, 99) * 1e3:.2f}",
            f"{cold.max() * 1e3:.1f}",
        ],
        [
            "the tracker on the map with 1,000 more marks "
            f"({ratio(big.sum(), small.sum())} of the 14-mark map)",
            f"{n / big.sum():.0f}",
            f"{np.median(big) * 1e3:.2f} / {np.percentile(big, 99) * 1e3:.2f}",
            f"{big.max() * 1e3:.1f}",
        ],
        [
            "association of a frame with three detections (ms, median)",
            "",
            f"{association_ms(drive, found, records, recognizer):.3f}",
            "",
        ],
    ]
    print_table(
        f"speed on the coded aisle, {n} frames, one core",
        ["", "frames/s", "ms median / p99", "ms max"],
        speed,
    )


if __name__ == "__main__":
    main()
