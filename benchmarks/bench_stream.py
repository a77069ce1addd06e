"""Frames per second of watching a recorded video and of batch recognition, beside decoding alone.

Records simulated 512 x 480 lab frames (thesis §3.3.2's frame buffer) as a lossless FFV1 video
and as MJPG (what USB cameras send), and as a folder of PNG files, then times, median of
several runs:

* ``cv2 read``: ``cv2.VideoCapture.read`` alone (decode and colour conversion by FFmpeg);
* ``decode``: iterating :func:`~vislandmark.sources.open_source` (adds the gray conversion);
* ``recognize``: :meth:`Recognizer.recognize` on frames already in memory, every built-in target;
* ``watch``: :func:`~vislandmark.sources.watch`, decoding and recognising every frame (and every
  3rd frame);
* ``batch``: :func:`~vislandmark.apps.run_batch` over the PNG folder on 1 and 2 processes,
  PNG decoding and the JSON file included; the pool's start-up (spawned processes importing
  OpenCV and building the recognizer) is timed apart, and the rate after it printed.

Run: ``python benchmarks/bench_stream.py [--frames N] [--runs N]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import cv2

import vislandmark as vl
from vislandmark import synth
from vislandmark.apps import RecognizerSpec, run_batch, watch
from vislandmark.sources import open_source

SCENES = ("lab", "fig6.2", "outlet-3.5m", "switch-3.9m", "machine-1.5m", "clutter")


def record(folder: Path, frames: int) -> dict[str, Path]:
    """The same frames as an FFV1 video, an MJPG video and a folder of PNG files."""
    images = [synth.render_lab(name, seed=i).image for i, name in enumerate(SCENES * 2)]
    paths = {"FFV1": folder / "run-ffv1.avi", "MJPG": folder / "run-mjpg.avi"}
    for codec, path in paths.items():
        writer = cv2.VideoWriter(
            str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*codec), 30.0, (512, 480), False
        )
        for i in range(frames):
            writer.write(images[i % len(images)])
        writer.release()
    pngs = folder / "png"
    pngs.mkdir()
    for i in range(frames):
        cv2.imwrite(str(pngs / f"f{i:05d}.png"), images[i % len(images)])
    paths["PNG"] = pngs
    return paths


def timed(fn, runs: int) -> float:
    """Median seconds of ``runs`` calls."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def cv2_read(path: Path) -> int:
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="frames recorded (default 150)")
    parser.add_argument("--runs", type=int, default=5, help="runs per measurement (median)")
    args = parser.parse_args()
    n = args.frames
    recognizer = vl.Recognizer(vl.builtin_targets())
    with tempfile.TemporaryDirectory() as tmp:
        paths = record(Path(tmp), n)
        in_memory = [f.image for f in open_source(paths["FFV1"])]
        rows = []
        for codec in ("FFV1", "MJPG"):
            video = paths[codec]
            rows.append((f"cv2 read, {codec}", timed(lambda v=video: cv2_read(v), args.runs), n))
            rows.append(
                (f"decode, {codec}", timed(lambda v=video: list(open_source(v)), args.runs), n)
            )
        rows.append(
            (
                "recognize (in memory)",
                timed(lambda: [recognizer.recognize(f) for f in in_memory], args.runs),
                n,
            )
        )
        for codec in ("FFV1", "MJPG"):
            video = paths[codec]
            rows.append(
                (f"watch, {codec}", timed(lambda v=video: watch(v, recognizer), args.runs), n)
            )
        rows.append(
            (
                "watch, FFV1, no read-ahead",
                timed(lambda: watch(paths["FFV1"], recognizer, prefetch=0), args.runs),
                n,
            )
        )
        rows.append(
            (
                "watch, MJPG, every 3rd",
                timed(lambda: watch(paths["MJPG"], recognizer, every=3), args.runs),
                n,
            )
        )
        out = Path(tmp) / "out.jsonl"
        for workers in (1, 2):
            rows.append(
                (
                    f"batch PNG, {workers} process{'es' * (workers > 1)}",
                    timed(
                        lambda w=workers: run_batch(
                            paths["PNG"],
                            RecognizerSpec(),
                            out,
                            workers=w,
                            resume=False,
                            progress=False,
                        ),
                        max(3, args.runs // 2),
                    ),
                    n,
                )
            )
        first = sorted(paths["PNG"].iterdir())[:2]
        startup = timed(
            lambda: run_batch(
                first, RecognizerSpec(), out, workers=2, resume=False, progress=False
            ),
            3,
        )
    print(f"{n} frames of 512 x 480, median of {args.runs} runs, {os.cpu_count()} cores")
    print(f"{'':<26} {'s':>7} {'frames/s':>9} {'ms/frame':>9}")
    for label, seconds, count in rows:
        print(f"{label:<26} {seconds:7.3f} {count / seconds:9.1f} {1000 * seconds / count:9.2f}")
    print(
        f"batch pool start-up (2 processes, 2 images): {startup:.3f} s; 2 processes after it: "
        f"{n / max(rows[-1][1] - startup, 1e-9):.1f} frames/s"
    )


if __name__ == "__main__":
    main()
