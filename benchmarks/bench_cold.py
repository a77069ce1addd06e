"""Cold start: whole fresh processes, as a user starts them, timed from outside.

Prints the median wall time of each command over fresh processes (after one warm-up run each,
so that Numba's cache holds the kernels and Python's the byte code: ``PYTHONDONTWRITEBYTECODE``
is cleared for them, as on a user's machine), the commands taken in turn run after run so that a
machine's drift falls on all of them alike, and each median against the interpreter that
imports NumPy and OpenCV alone (the floor the package adds to):

* ``python -c pass``; ``import numpy, cv2``; ``import vislandmark``;
* ``vislandmark recognize one.png`` of one 512 x 480 frame (the engine as installed: NumPy for
  so small a job), and the same with ``VISLANDMARK_ENGINE=numba`` (Numba imported and the
  frame's kernels loaded from the cache) and ``=numpy``;
* ``vislandmark locate one.png --map map.yaml``, the frame's pose from the lab scene's map (the
  engine as installed, NumPy for one image, as ``recognize``).

    python benchmarks/bench_cold.py [--runs N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
from _common import lab_frame, print_table

from vislandmark import synth

SCRIPT = Path(sys.executable).with_name("vislandmark")
VISLANDMARK = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "vislandmark.cli"]
"""The console script beside this interpreter (or the package's command line module)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="fresh processes per command")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        image = str(Path(folder) / "one.png")
        cv2.imwrite(image, lab_frame())
        mark_map = str(Path(folder) / "map.yaml")
        synth.lab_scene("lab")[0].mark_map().save(mark_map)
        cleared = ("VISLANDMARK_ENGINE", "PYTHONDONTWRITEBYTECODE")
        env = {k: v for k, v in os.environ.items() if k not in cleared}
        commands = {
            "python -c pass": ([sys.executable, "-c", "pass"], env),
            "import numpy, cv2": ([sys.executable, "-c", "import numpy, cv2"], env),
            "import vislandmark": ([sys.executable, "-c", "import vislandmark"], env),
            "recognize one.png": ([*VISLANDMARK, "recognize", image], env),
            "recognize one.png, numba": (
                [*VISLANDMARK, "recognize", image],
                env | {"VISLANDMARK_ENGINE": "numba"},
            ),
            "recognize one.png, numpy": (
                [*VISLANDMARK, "recognize", image],
                env | {"VISLANDMARK_ENGINE": "numpy"},
            ),
            "locate one.png": ([*VISLANDMARK, "locate", image, "--map", mark_map], env),
        }
        times: dict[str, list[float]] = {name: [] for name in commands}
        for run in range(args.runs + 1):
            for name, (argv, environment) in commands.items():
                start = time.perf_counter()
                subprocess.run(argv, env=environment, check=True, capture_output=True)
                if run:  # the first round warms the caches (and compiles the kernels once)
                    times[name].append(time.perf_counter() - start)
    medians = {name: statistics.median(t) for name, t in times.items()}
    floor = medians["import numpy, cv2"]
    rows = [
        [name, medians[name], min(t), max(t), f"{medians[name] / floor:.2f}"]
        for name, t in times.items()
    ]
    print_table(
        f"Fresh processes, wall seconds over {args.runs} runs each",
        ["command", "median s", "min s", "max s", "/ import numpy, cv2"],
        rows,
    )


if __name__ == "__main__":
    main()
