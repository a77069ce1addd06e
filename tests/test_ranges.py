"""Ranges in the resection: `resect(..., ranges=, range_sigma=)` for data that come as bearings
and ranges, on drawn marks and on the real MRCLAM sightings."""

from __future__ import annotations

import math

import mrclam
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark.pose import DegenerateGeometry, InconsistentBearings

MARKS = np.array([[4.0, 1.0], [5.0, -1.5], [3.0, 3.0], [6.0, 2.0]])


def _measured(truth, marks):
    x, y, h = truth
    bearings = np.arctan2(marks[:, 1] - y, marks[:, 0] - x) - h
    bearings = (bearings + math.pi) % (2 * math.pi) - math.pi
    return bearings, np.hypot(marks[:, 0] - x, marks[:, 1] - y)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-1.0, 1.0), y=st.floats(-1.0, 1.0), heading=st.floats(-0.5, 0.5))
def test_two_marks_with_their_ranges_give_the_pose(x, y, heading):
    bearings, ranges = _measured((x, y, heading), MARKS[:2])
    pose = vl.resect(bearings, MARKS[:2], ranges=ranges)
    assert pose.vector == pytest.approx([x, y, heading], abs=1e-6)
    with pytest.raises(DegenerateGeometry):
        vl.resect(bearings, MARKS[:2])


def test_one_range_is_the_distance_and_ranges_tighten_the_pose():
    truth = (0.3, -0.2, 0.1)
    bearings, ranges = _measured(truth, MARKS)
    rng = np.random.default_rng(3)
    noisy = bearings + rng.normal(0, math.radians(0.5), len(bearings))
    one = np.full(len(ranges), np.nan)
    one[1] = ranges[1]
    a = vl.resect(noisy, MARKS, ranges=one, range_sigma=0.05)
    b = vl.resect(noisy, MARKS, distance=ranges[1], distance_index=1)
    assert np.allclose(a.vector, b.vector) and np.allclose(a.covariance, b.covariance)
    every = vl.resect(noisy, MARKS, ranges=ranges * (1 + rng.normal(0, 0.02, 4)))
    plain = vl.resect(noisy, MARKS)
    assert np.trace(every.covariance[:2, :2]) < np.trace(plain.covariance[:2, :2])
    assert every.dof == plain.dof + 4


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"ranges": [1.0, 2.0]}, "`ranges` must hold 4"),
        ({"ranges": [1.0, -2.0, np.nan, np.nan]}, "`ranges` must be positive"),
        ({"ranges": [1.0, 2.0, 3.0, 4.0], "range_sigma": 0.0}, "`range_sigma` must be positive"),
        ({"ranges": [1.0, 2.0, 3.0, 4.0], "distance": 2.0}, "`distance` and `ranges`"),
        ({"ranges": "far"}, "`ranges` must be numbers"),
    ],
)
def test_bad_ranges_are_refused_by_name(kwargs, says):
    bearings, _ = _measured((0.0, 0.0, 0.0), MARKS)
    with pytest.raises((TypeError, ValueError), match=says):
        vl.resect(bearings, MARKS, **kwargs)


def test_real_bearings_and_ranges_fix_the_pose_better_than_bearings_alone():
    """MRCLAM's ranges come from each landmark's apparent size (2.5 % median error): with them
    the snapshots of the excerpt are fixed closer to the motion-capture truth."""
    s = mrclam.read()
    marks = {int(i): (x, y) for i, x, y in mrclam.landmarks()}
    errors = {"bearings": [], "ranges": []}
    for i in range(0, len(s), 3):
        xy = np.array([marks[int(k)] for k in s.landmarks[i]])
        t = s.truth[i]
        for kind, extra in (("bearings", {}), ("ranges", {"ranges": s.ranges[i]})):
            try:
                p = vl.resect(s.bearings[i], xy, **extra)
            except (DegenerateGeometry, InconsistentBearings):
                continue
            errors[kind].append(math.hypot(p.x - t[0], p.y - t[1]))
    with_ranges, alone = np.array(errors["ranges"]), np.array(errors["bearings"])
    assert len(with_ranges) >= 0.9 * len(alone)
    # this stretch's bearings are biased by a steady -0.6 to -1.7 degrees per landmark, so
    # neither is within the few centimetres of the whole sets: the ranges still halve the tail
    assert np.median(with_ranges) < np.median(alone) and np.percentile(with_ranges, 90) <= 0.40
    assert np.percentile(with_ranges, 90) < 0.8 * np.percentile(alone, 90)
