"""track on a simulated 60 s drive: frames per second including decoding, and the error table.

The drive (:func:`vislandmark.synth.drive.simulate_drive`, 25 frames/s, about 24 m) is rendered
once and written as an MCAP bag; ``track`` then reads it back (decoding every frame) on one
core. The error table sweeps the odometry's heading drift (0-4°/m) and scale error (0-3 %),
with the dead-reckoning error of odometry alone for comparison; the second table holds the
drift at 3°/m and the scale at 3 % and makes the bearings look real: sideways noise on the
detections' centres (0.1-0.3°, 1.6-4.9 pixels) or a focal length 1 % off.

    python benchmarks/bench_track.py [--duration 60] [--fps 25] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import tempfile
import time

import numpy as np

from vislandmark.apps.recording import record_drive
from vislandmark.apps.track import track
from vislandmark.pose import Camera
from vislandmark.recognition import Recognizer
from vislandmark.sources import CapturedFrame
from vislandmark.sources.bags import BagSource, read_odometry
from vislandmark.synth.drive import simulate_drive
from vislandmark.targets import builtin_targets


class Perturbed:
    """A recognizer whose detections' centres move sideways by N(0, px) pixels."""

    def __init__(self, mark_map, px: float, seed: int = 0) -> None:
        wanted = {m.target for m in mark_map.marks}
        self.recognizer = Recognizer([t for t in builtin_targets() if t.name in wanted])
        self.rng, self.px = np.random.default_rng(seed), px

    def recognize(self, image):
        out = self.recognizer.recognize(image)
        moved = tuple(
            dataclasses.replace(d, center=(d.center[0] + self.rng.normal(0, self.px), d.center[1]))
            for d in out.detections
        )
        return dataclasses.replace(out, detections=moved)


def errors(drive, records):
    """Position error (m) and heading error (degrees) of the frames with a pose, and the start."""
    start = next(i for i, r in enumerate(records) if r.pose is not None)
    est = np.array([[r.pose.x, r.pose.y, r.pose.heading] for r in records[start:]])
    e, dh = drive.pose_errors(est, range(start, start + len(est)))
    return e, np.degrees(dh), start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds")
    parser.add_argument("--fps", type=float, default=25.0, help="frames per second")
    parser.add_argument("--out", help="folder for the bags (default: a temporary one)")
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="bench_track_")
    print(f"rendering a {args.duration:g} s drive at {args.fps:g} frames/s ...", flush=True)
    drives = {}
    rows = []
    for drift_deg in (0.0, 1.0, 2.0, 3.0, 4.0):
        for scale in (0.0, 0.03):
            drives[drift_deg, scale] = simulate_drive(
                args.duration, args.fps, scale_error=scale, heading_drift=math.radians(drift_deg)
            )
    base = drives[3.0, 0.03]
    path = os.path.join(out, "drive")
    t0 = time.perf_counter()
    record_drive(base, path, "mcap")
    print(f"written {path} in {time.perf_counter() - t0:.1f} s", flush=True)
    frames = list(BagSource(path))  # warm the recognizer's kernels and the file cache
    del frames
    t0 = time.perf_counter()
    records = list(track(path, base.mark_map(), camera=base.camera, odometry=read_odometry(path)))
    elapsed = time.perf_counter() - t0
    print(
        f"\ntrack, one core, decoding included: {len(records)} frames in {elapsed:.2f} s = "
        f"{len(records) / elapsed:.0f} frames/s\n"
    )
    images = [f.image for f in BagSource(path)]
    print(
        "drift °/m  scale  odometry alone max cm  median cm  p95 cm  heading median °  "
        "heading p95 °  start frame"
    )
    for (drift_deg, scale), drive in drives.items():
        odo = drive.odometry
        frames = _frames(drive, images)
        recs = list(track(frames, drive.mark_map(), camera=drive.camera, odometry=odo))
        e, dh, start = errors(drive, recs)
        dead = np.hypot(*(drive.dead_reckoning()[:, :2] - drive.truth[:, :2]).T).max()
        rows.append((drift_deg, scale, dead, e, dh, start))
        print(
            f"{drift_deg:9.1f}  {scale * 100:4.0f}%  {dead * 100:21.1f}  "
            f"{np.median(e) * 100:9.2f}  {np.percentile(e, 95) * 100:6.2f}  "
            f"{np.median(dh):16.3f}  {np.percentile(dh, 95):13.3f}  {start:11d}",
            flush=True,
        )
    print(
        "\nat 3°/m and 3 %, real-looking bearings:\n"
        "bearings               median cm  p95 cm  heading median °  heading p95 °  start frame"
    )
    px_per_deg = base.camera.fx * math.pi / 180
    c = base.camera
    for name, px, focal in (
        ("noise 0.1°", 0.1 * px_per_deg, 1.0),
        ("noise 0.2°", 0.2 * px_per_deg, 1.0),
        ("noise 0.3°", 0.3 * px_per_deg, 1.0),
        ("focal length +1 %", 0.0, 1.01),
        ("focal length -1 %", 0.0, 0.99),
    ):
        camera = Camera(c.width, c.height, c.fx * focal, c.fy * focal, c.cx, c.cy)
        recs = list(
            track(
                _frames(base, images),
                base.mark_map(),
                camera=camera,
                odometry=base.odometry,
                recognizer=Perturbed(base.mark_map(), px),
            )
        )
        e, dh, start = errors(base, recs)
        print(
            f"{name:<21}  {np.median(e) * 100:9.2f}  {np.percentile(e, 95) * 100:6.2f}  "
            f"{np.median(dh):16.3f}  {np.percentile(dh, 95):13.3f}  {start:11d}",
            flush=True,
        )


def _frames(drive, images):
    return (
        CapturedFrame(i, float(s), img, "sim")
        for i, (s, img) in enumerate(zip(drive.stamps, images))
    )


if __name__ == "__main__":
    main()
