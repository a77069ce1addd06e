"""Shared helpers of the benchmark scripts: frames, timing, tables."""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Callable

import cv2
import numpy as np

from vislandmark import Camera, LogTable, synth
from vislandmark._engine import ENGINES


def add_engine_option(parser: argparse.ArgumentParser) -> None:
    """``--engine``: who runs the sparse stages, as the package's ``engine`` arguments."""
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default="auto",
        help="who runs the sparse stages (auto: the compiled kernels when Numba is installed)",
    )


def single_thread() -> None:
    """Time one core's work: OpenCV's own thread pool off."""
    cv2.setNumThreads(1)


def lab_frame(width: int = 512, height: int = 480, seed: int = 0) -> np.ndarray:
    """The demo's lab scene seen by a camera of the given size with the thesis's field of view."""
    scene, view, options = synth.lab_scene("lab")
    thesis = Camera.thesis()
    camera = Camera(
        width,
        height,
        thesis.fx * width / thesis.width,
        thesis.fy * height / thesis.height,
        (width - 1) / 2,
        (height - 1) / 2,
    )
    view = dataclasses.replace(view, camera=camera)
    return synth.render(scene, view, seed=seed, **options).image


def median_ms(fn: Callable[[], object], runs: int = 200, warmup: int = 5) -> float:
    """Median wall time of ``fn()`` over ``runs`` calls, milliseconds."""
    for _ in range(warmup):
        fn()
    times = np.empty(runs)
    for i in range(runs):
        start = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1000.0)


def bare_pass(table: LogTable, threshold: int = 40) -> Callable[[np.ndarray], np.ndarray]:
    """The least any edge finder must do: cv2.LUT, central difference, threshold."""
    values = table.values

    def run(frame: np.ndarray) -> np.ndarray:
        log = cv2.LUT(frame, values)
        diff = cv2.absdiff(log[:, 2:], log[:, :-2])
        return cv2.threshold(diff, threshold, 255, cv2.THRESH_BINARY)[1]

    return run


def print_table(title: str, header: list[str], rows: list[list[object]]) -> None:
    """A plain aligned text table."""
    cells = [[f"{c:.3f}" if isinstance(c, float) else str(c) for c in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)))
    print("  ".join("-" * w for w in widths))
    for row in cells:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)))


def ratio(a: float, b: float) -> str:
    """a / b as 'N.NNx'."""
    return f"{a / b:.2f}x" if b > 0 and math.isfinite(a / b) else "-"
