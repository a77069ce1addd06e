"""The MRCLAM excerpt and its loader: one stretch, bearings that fit the truth, odometry with
the stated error."""

from __future__ import annotations

import math

import mrclam
import numpy as np


def test_the_excerpt_is_one_stretch_whose_bearings_fit_the_truth():
    whole = mrclam.read()
    assert len(mrclam.stretches(whole)) == 1
    assert len(whole) == 687 and sum(len(b) for b in whole.bearings) == 2326
    marks = {int(i): (x, y) for i, x, y in mrclam.landmarks()}
    errors = []
    for (x, y, h), ids, bearings in zip(whole.truth, whole.landmarks, whole.bearings):
        for k, b in zip(ids, bearings):
            mx, my = marks[k]
            predicted = math.atan2(my - y, mx - x) - h
            errors.append((b - predicted + math.pi) % (2 * math.pi) - math.pi)
    errors = np.degrees(errors)
    assert abs(np.median(errors)) < 2.0 and np.percentile(np.abs(errors), 95) < 4.0


def test_the_made_odometry_is_long_and_drifts_as_stated():
    s = mrclam.read()
    odo = mrclam.odometry(s)
    t = s.truth
    turn = (np.diff(t[:, 2]) + math.pi) % (2 * math.pi) - math.pi
    mid = t[:-1, 2] + turn / 2
    forward = np.abs(np.diff(t[:, 0]) * np.cos(mid) + np.diff(t[:, 1]) * np.sin(mid))
    read = np.hypot(np.diff(odo.x), np.diff(odo.y))
    assert np.allclose(read, 1.03 * forward, atol=1e-12)
    extra = np.diff(odo.heading) - turn
    assert np.allclose(extra, math.radians(3.0) * forward, atol=1e-12)
    assert np.allclose(odo.stamp, (s.events - s.events[0]) * 0.1)


def test_a_detection_gives_back_its_bearing():
    s = mrclam.read()
    cam = mrclam.camera()
    for i in (0, 300, 686):
        got = [cam.bearing(*d.center) for d in mrclam.detections(s, i, cam)]
        assert np.allclose(got, s.bearings[i], atol=1e-9)
