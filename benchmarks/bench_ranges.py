"""Bearings and ranges against bearings alone: one pose per MRCLAM snapshot, by `vl.resect`.

The MRCLAM sightings carry each landmark's range from its apparent size (2.5 % median error,
7.5 % p90, the dataset's README); with the landmarks' ids kept, every snapshot of three or more
sightings is resected from its bearings alone and from its bearings and ranges
(``range_sigma`` 5 %), and each pose is compared with the motion-capture truth. A snapshot whose
residual test fails and whose wrong sighting cannot be singled out (fewer than five marks) gives
no pose and is counted.

    python benchmarks/bench_ranges.py [--mrclam DIR] [--every 5]

DIR holds ``set1/``, ``set2/``, ... (default: the excerpt in ``tests/data/mrclam``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from _common import print_table

import vislandmark as vl
from vislandmark.pose import DegenerateGeometry, InconsistentBearings

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import mrclam  # noqa: E402


def errors(directory, every: int) -> dict:
    """Per method: the position errors (metres), the snapshots without a pose, the ms each."""
    s = mrclam.read(directory)
    marks = {int(i): (x, y) for i, x, y in mrclam.landmarks(directory)}
    out = {m: ([], 0, []) for m in ("bearings", "bearings and ranges")}
    for i in range(0, len(s), every):
        xy = np.array([marks[int(k)] for k in s.landmarks[i]])
        t = s.truth[i]
        for method, extra in (("bearings", {}), ("bearings and ranges", {"ranges": s.ranges[i]})):
            errs, failed, ms = out[method]
            start = time.perf_counter()
            try:
                p = vl.resect(s.bearings[i], xy, **extra)
            except (DegenerateGeometry, InconsistentBearings):
                out[method] = (errs, failed + 1, ms)
                continue
            ms.append(1000 * (time.perf_counter() - start))
            errs.append(math.hypot(p.x - t[0], p.y - t[1]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mrclam", type=Path, default=None, help="folder of MRCLAM sets")
    parser.add_argument("--every", type=int, default=5, help="every Nth snapshot")
    args = parser.parse_args()
    sets = (
        {"excerpt": mrclam.EXCERPT}
        if args.mrclam is None
        else {d.name: d for d in sorted(args.mrclam.iterdir()) if (d / "poses.csv").exists()}
    )
    rows = []
    for name, directory in sets.items():
        for method, (errs, failed, ms) in errors(directory, args.every).items():
            e = np.array(errs)
            rows.append(
                [
                    name,
                    method,
                    len(e),
                    failed,
                    f"{np.median(e) * 100:.1f}",
                    f"{np.percentile(e, 90) * 100:.1f}",
                    f"{np.median(ms):.2f}",
                ]
            )
    print_table(
        "one pose a snapshot, against the motion-capture truth",
        ["set", "method", "poses", "no pose", "median cm", "p90 cm", "ms median"],
        rows,
    )


if __name__ == "__main__":
    main()
