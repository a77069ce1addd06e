"""Soak run: many synthetic frames through the recognizer, and watch on a looping video, with
resident memory reported at the start, the middle and the end.

A vehicle runs unattended for hours; memory that creeps up per frame ends it. Phase 1 feeds
``--frames`` frames (default 100,000) to one :class:`~vislandmark.Recognizer` with every
built-in target: simulated lab scenes of several marks and seeds, each frame a fresh array with
its own light level (a LUT from :func:`~vislandmark.teach.dim_frame`) and a fresh sub-window, so
shapes and contents keep changing. Phase 2 records a short FFV1 video and plays it through
:func:`~vislandmark.sources.watch` over and over (the source is opened again for every pass, as
a looping player would), ``--passes`` times.

Resident memory (RSS) is read from ``/proc/self/statm`` after a warm-up, at the middle and at
the end; the verdict is "flat" when the second half grew by less than ``--tolerance`` MB.

Run: ``python benchmarks/bench_soak.py [--frames N] [--passes N] [--tolerance MB]``
"""

from __future__ import annotations

import argparse
import gc
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import vislandmark as vl
from vislandmark import synth
from vislandmark.apps import watch
from vislandmark.sources import open_source
from vislandmark.teach import dim_frame

SCENES = ("lab", "fig6.2", "outlet-3.5m", "switch-3.9m", "machine-1.5m", "clutter")
PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """Resident set size of this process, MB (``/proc/self/statm``, second field)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 1e6


def frames_pool(seeds: int = 4) -> list[np.ndarray]:
    """Simulated frames of every scene with a few noise seeds."""
    return [synth.render_lab(name, seed=s).image for name in SCENES for s in range(seeds)]


def light_luts(table: vl.LogTable) -> list[np.ndarray]:
    """Reading -> reading under 0.4 to 1.0 times the light, as uint8 LUTs."""
    ramp = np.arange(256, dtype=np.uint8)[None, :]
    return [dim_frame(ramp, table, k)[0] for k in np.linspace(0.4, 1.0, 7)]


def soak_recognizer(frames: int) -> dict:
    """Phase 1: ``frames`` fresh frames through one recognizer."""
    recognizer = vl.Recognizer(vl.builtin_targets())
    pool = frames_pool()
    luts = light_luts(recognizer.table)
    rng = np.random.default_rng(0)
    offsets = rng.integers(0, 33, size=(997, 4))

    def frame_at(i: int) -> np.ndarray:
        base = pool[i % len(pool)]
        top, left, bottom, right = offsets[i % len(offsets)]
        window = base[top : base.shape[0] - bottom, left : base.shape[1] - right]
        return cv2.LUT(window, luts[i % len(luts)])

    warmup = min(500, max(frames // 10, 1))
    for i in range(warmup):
        recognizer.recognize(frame_at(i))
    gc.collect()
    marks = {"start": rss_mb()}
    detections = 0
    start = time.perf_counter()
    for i in range(frames):
        detections += len(recognizer.recognize(frame_at(warmup + i)).detections)
        if i == frames // 2:
            marks["middle"] = rss_mb()
    elapsed = time.perf_counter() - start
    gc.collect()
    marks["end"] = rss_mb()
    return {"frames": frames, "rss": marks, "fps": frames / elapsed, "detections": detections}


def record_video(folder: Path, frames: int) -> Path:
    """A lossless FFV1 video of simulated lab frames."""
    images = frames_pool(seeds=2)
    path = folder / "loop.avi"
    writer = cv2.VideoWriter(
        str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (512, 480), False
    )
    if not writer.isOpened():
        raise SystemExit("cannot write an FFV1 video with this OpenCV build")
    for i in range(frames):
        writer.write(images[i % len(images)])
    writer.release()
    return path


def soak_watch(passes: int, video_frames: int) -> dict:
    """Phase 2: watch over a looping video, ``passes`` times."""
    recognizer = vl.Recognizer(vl.builtin_targets())
    with tempfile.TemporaryDirectory() as tmp:
        path = record_video(Path(tmp), video_frames)

        def play() -> int:
            summary = watch(open_source(path), recognizer, progress=False)
            if summary.dropped or summary.error:
                raise SystemExit(f"watch dropped frames: {summary.format()}")
            return summary.frames

        play()
        gc.collect()
        marks = {"start": rss_mb()}
        total = 0
        start = time.perf_counter()
        for p in range(passes):
            total += play()
            if p == passes // 2:
                marks["middle"] = rss_mb()
        elapsed = time.perf_counter() - start
        gc.collect()
        marks["end"] = rss_mb()
    return {"frames": total, "rss": marks, "fps": total / elapsed, "passes": passes}


def verdict(rss: dict, tolerance: float) -> str:
    growth = rss["end"] - rss["middle"]
    word = "flat" if growth < tolerance else "GROWING"
    return (
        f"{word}: {rss['end'] - rss['start']:+.1f} MB over the run, {growth:+.1f} MB over its "
        f"second half (tolerance {tolerance:g} MB)"
    )


def report(title: str, result: dict, tolerance: float) -> bool:
    rss = result["rss"]
    print(f"{title}: {result['frames']} frames, {result['fps']:.0f} frames/s")
    print(
        f"  RSS start {rss['start']:.1f} MB, middle {rss['middle']:.1f} MB, end {rss['end']:.1f} MB"
    )
    print(f"  verdict: {verdict(rss, tolerance)}")
    return rss["end"] - rss["middle"] < tolerance


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000, help="recognizer frames (100000)")
    parser.add_argument("--passes", type=int, default=20, help="passes over the video (20)")
    parser.add_argument("--video-frames", type=int, default=150, help="frames of the video (150)")
    parser.add_argument("--tolerance", type=float, default=4.0, help="MB allowed (4)")
    args = parser.parse_args()
    if args.frames < 2 or args.passes < 2 or args.video_frames < 1:
        parser.error("--frames and --passes must be 2 or more, --video-frames 1 or more")
    cv2.setNumThreads(1)
    print(f"vislandmark {vl.__version__}, OpenCV {cv2.__version__}, NumPy {np.__version__}")
    ok = report("recognizer", soak_recognizer(args.frames), args.tolerance)
    result = soak_watch(args.passes, args.video_frames)
    ok &= report(f"watch, {result['passes']} passes of a looping video", result, args.tolerance)
    print("verdict: memory flat" if ok else "verdict: memory grows")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
