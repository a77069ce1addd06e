"""Accuracy and speed of the pose solvers (thesis App. A; ToTal, Pierlot & Van Droogenbroeck 2014).

Prints two tables:

1. Pose error against bearing noise (0.01° to 1°) and mark geometry, for the closed form
   (three marks, :func:`triangulate3`) and the least squares (five marks, :func:`resect`):
   median and 95th percentile of the position error (mm) and of the heading error (degrees),
   and how many trials were refused as degenerate.
2. Time per solve, median over many single calls, microseconds.

Run: ``python benchmarks/bench_localize.py``
"""

from __future__ import annotations

import math

import numpy as np
from _common import median_ms

from vislandmark.pose import DegenerateGeometry, InconsistentBearings, Pose, resect, triangulate3
from vislandmark.tracking import PoseFilter
from vislandmark.tracking.motion import MotionNoise

TRIALS = 400
NOISE_DEG = (0.01, 0.05, 0.1, 0.5, 1.0)
RANGE_M = (3.0, 5.0)


def geometry(name: str, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A true pose and ``n`` marks: 'good' spread over 120°, 'narrow' within a 30° view,
    'near-singular' with the vehicle 2 % of the radius off the circle through the marks."""
    heading = rng.uniform(-math.pi, math.pi)
    truth = np.array([0.0, 0.0, heading])
    if name == "near-singular":
        radius = 3.0
        centre = np.array([radius * 0.98, 0.0])
        angles = np.radians(np.linspace(-50, 50, n)) + rng.uniform(-0.02, 0.02, n)
        xy = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
        rot = np.array(
            [[math.cos(heading), -math.sin(heading)], [math.sin(heading), math.cos(heading)]]
        )
        return truth, xy @ rot.T
    spread = {"good": 120.0, "narrow": 30.0}[name]
    angles = heading + np.radians(np.linspace(-spread / 2, spread / 2, n))
    angles += rng.uniform(-0.02, 0.02, n)
    ranges = rng.uniform(*RANGE_M, n)
    return truth, ranges[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])


def bearings_to(truth: np.ndarray, xy: np.ndarray) -> np.ndarray:
    b = np.arctan2(xy[:, 1] - truth[1], xy[:, 0] - truth[0]) - truth[2]
    return (b + math.pi) % (2 * math.pi) - math.pi


def errors(solver, name: str, noise_deg: float, n: int, seed: int):
    rng = np.random.default_rng(seed)
    sigma = math.radians(noise_deg)
    pos, head, refused = [], [], 0
    for _ in range(TRIALS):
        truth, xy = geometry(name, rng, n)
        b = bearings_to(truth, xy) + rng.normal(0, sigma, n)
        try:
            pose = solver(b, xy, sigma)
        except (DegenerateGeometry, InconsistentBearings):
            refused += 1
            continue
        pos.append(math.hypot(pose.x - truth[0], pose.y - truth[1]))
        head.append(abs((pose.heading - truth[2] + math.pi) % (2 * math.pi) - math.pi))
    pos, head = np.array(pos) * 1000, np.degrees(head)
    return np.median(pos), np.percentile(pos, 95), np.median(head), np.percentile(head, 95), refused


def accuracy_table() -> None:
    solvers = [
        ("closed form, 3 marks", 3, lambda b, xy, s: triangulate3(b, xy, sigma=s)),
        ("least squares, 5 marks", 5, lambda b, xy, s: resect(b, xy, s, alpha=1e-9)),
    ]
    print(f"Pose error, {TRIALS} trials per row, marks {RANGE_M[0]:g}-{RANGE_M[1]:g} m away")
    header = (
        f"{'solver':<24} {'geometry':<14} {'noise °':>8} {'pos med mm':>11} {'pos 95% mm':>11} "
        f"{'head med °':>11} {'head 95% °':>11} {'refused':>8}"
    )
    print(header)
    print("-" * len(header))
    for label, n, solver in solvers:
        for name in ("good", "narrow", "near-singular"):
            for k, noise in enumerate(NOISE_DEG):
                pm, p95, hm, h95, refused = errors(solver, name, noise, n, seed=k)
                print(
                    f"{label:<24} {name:<14} {noise:>8.2f} {pm:>11.2f} {p95:>11.2f} "
                    f"{hm:>11.4f} {h95:>11.4f} {refused:>8d}"
                )
    print()


def median_us(fn, runs: int = 2000) -> float:
    """Median wall time of ``fn()``, microseconds."""
    return median_ms(fn, runs, warmup=0) * 1000.0


def timing_table() -> None:
    rng = np.random.default_rng(1)
    truth, xy3 = geometry("good", rng, 3)
    b3 = bearings_to(truth, xy3)
    truth5, xy5 = geometry("good", rng, 5)
    b5 = bearings_to(truth5, xy5) + rng.normal(0, math.radians(0.1), 5)
    bad = b5.copy()
    bad[2] += math.radians(5)
    sigma = math.radians(0.1)
    start = Pose(*truth5, np.diag([1e-4, 1e-4, 1e-4]))

    def filter_step():
        filt = PoseFilter(
            start, noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0)
        )
        filt.predict(0.05, 0.001)
        filt.update(float(b5[0]), xy5[0], sigma)

    rows = [
        ("triangulate3 (ToTal), 3 marks", lambda: triangulate3(b3, xy3)),
        ("resect, 3 marks", lambda: resect(b3, xy3)),
        ("resect, 5 marks", lambda: resect(b5, xy5, sigma)),
        ("resect, 5 marks, one outlier dropped", lambda: resect(bad, xy5, sigma)),
        ("PoseFilter predict + update", filter_step),
    ]
    print("Time per solve (median of 2000 calls)")
    print(f"{'call':<40} {'µs':>8}")
    print("-" * 49)
    for label, fn in rows:
        print(f"{label:<40} {median_us(fn):>8.1f}")


if __name__ == "__main__":
    accuracy_table()
    timing_table()
