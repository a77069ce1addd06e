"""A claim needs evidence that rules out the poses the prior allows: the demo's drive from the
true start with a loose prior and no mount height, where the recognizer reads the outlet card
as a switch plate frame after frame, claims no pose beyond 3 sigma."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vislandmark import Camera, Pose, Recognizer, Tracker, builtin_target
from vislandmark.synth.drive import simulate_drive

CHI2_3_997 = 14.16
FRAMES = 45
"""The demo's drive is ambiguous from bearings alone until frame 35 or so; its first 45 frames
held 24 claims 1.2-1.5 m off at 0.3 m std before a frame's evidence was counted once."""


@pytest.fixture(scope="module")
def demo_start():
    drive = simulate_drive(60.0, 15.0, seed=0)
    mark_map = drive.mark_map()
    camera = Camera.thesis()
    targets = sorted({m.target for m in mark_map.marks})
    recognizer = Recognizer(
        [builtin_target(t) for t in targets], pixel_aspect=camera.fy / camera.fx
    )
    found = [recognizer.recognize(drive.image(i)).detections for i in range(FRAMES)]
    return drive, mark_map, camera, targets, found


def test_the_demo_drive_from_a_loose_true_start_claims_nothing_beyond_3_sigma(
    demo_start,
):
    drive, mark_map, camera, targets, found = demo_start
    x, y, heading = drive.truth[0]
    prior = Pose(x, y, heading, np.diag([0.25, 0.25, math.radians(10.0) ** 2]))
    tracker = Tracker(mark_map, camera, odometry=drive.odometry, prior=prior, recognized=targets)
    beyond = []
    for i, detections in enumerate(found):
        record = tracker.step(detections, float(drive.stamps[i]), frame=i)
        if record.pose is None:
            continue
        e = record.pose.vector - drive.truth[i]
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        if float(e @ np.linalg.solve(record.pose.covariance, e)) > CHI2_3_997:
            beyond.append((i, round(math.hypot(e[0], e[1]), 2)))
    assert beyond == []
    assert record.pose is not None  # the pose is claimed once the marks tell it apart
