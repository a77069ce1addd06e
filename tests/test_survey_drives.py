"""``survey`` on drives as a new user records them: any frame rate, the demo's own drive,
conflicting detections, the marks' facing, and ranges; against the simulator's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("gtsam")

import vislandmark as vl
from vislandmark.mapping import Sighting, estimate_map
from vislandmark.mapping.following import FollowedFrame
from vislandmark.mapping.keys import KnownKey, NewKey, detection_range, keyed_sightings
from vislandmark.mapping.reasons import DropReason
from vislandmark.pose import MarkMap, Pose
from vislandmark.sources import CapturedFrame
from vislandmark.synth import simulate_drive
from vislandmark.synth.aisle import WALL_Y, AislePath, aisle_drive, aisle_scene
from vislandmark.tracking.sightings import Sightings

AISLE_KNOWN = ("Q3", "Q4", "Q7")

WALL_FACING = -math.pi / 2
"""The aisle's wall faces -y."""


def _frames(drive):
    return [CapturedFrame(i, float(s), drive.image(i), "sim") for i, s in enumerate(drive.stamps)]


def _start(drive, std_xy, std_deg) -> Pose:
    x, y, h = drive.truth[0]
    return Pose(x, y, h, np.diag([std_xy**2, std_xy**2, math.radians(std_deg) ** 2]))


def _nearest(truth: MarkMap, mark):
    real = min(truth.marks, key=lambda m: math.hypot(m.x - mark.x, m.y - mark.y))
    return real, math.hypot(real.x - mark.x, real.y - mark.y)


@pytest.fixture(scope="module", params=[5.0, 10.0], ids=["5fps", "10fps"])
def aisle(request):
    """9 m along a coded aisle of 14 identical marks in 12 s, at up to 1.2 m/s: at 5 frames/s
    a mark moves by up to 5° between frames, nearly half the 13° between neighbours."""
    drive = aisle_drive(
        aisle_scene(14, heights="coded"),
        AislePath(end=9.0, forward_s=12.0),
        fps=request.param,
        camera_height=0.8,
    )
    known = MarkMap(tuple(m for m in drive.mark_map().marks if m.id in AISLE_KNOWN))
    result = vl.survey(
        _frames(drive),
        known,
        camera=drive.camera,
        odometry=drive.odometry,
        prior=_start(drive, 0.3, 5),
    )
    return drive, known, result


def test_each_mark_of_the_aisle_is_one_map_mark_at_a_low_frame_rate(aisle):
    drive, known, result = aisle
    truth = drive.mark_map()
    assert {m.id for m in result.marks if m.known} == set(AISLE_KNOWN)
    found = [_nearest(truth, m) for m in result.placed]
    real = [r.id for r, _ in found]
    assert len(set(real)) == len(real) >= 8, real
    assert not set(real) & set(AISLE_KNOWN)
    assert max(e for _, e in found) <= 0.15, found
    wide = [e for m, (_, e) in zip(result.placed, found) if m.parallax >= math.radians(10)]
    # the marks beyond the last known one, Q8 to Q13, lean on the odometry's scale
    assert len(wide) >= 6 and max(wide) <= 0.08 and np.median(wide) <= 0.03, wide
    # no mark is left out in fragments: whatever is left out is no placed mark's
    for m in result.left_out:
        assert m.code is not None
    assert len(result.left_out) <= 2


def test_surveyed_marks_are_written_with_the_facing_they_were_seen_from(aisle, tmp_path):
    _, _, result = aisle
    for m in result.placed:
        assert m.facing is not None
        assert abs(math.remainder(m.facing - WALL_FACING, 2 * math.pi)) <= math.radians(10)
    path = tmp_path / "map.yaml"
    result.map.save(path)
    read = MarkMap.load(path)
    for m in result.placed:
        assert read.get(m.id).facing == pytest.approx(m.facing, abs=1e-9)
        assert read.get(m.id).faces(m.x, m.y - 1.0) and not read.get(m.id).faces(m.x, m.y + 1.0)


def test_the_viewing_direction_points_back_to_either_wall_s_side():
    from vislandmark.mapping.triangulation import viewing_direction

    seen_from = np.array([[x, WALL_Y - 3.0] for x in np.linspace(-1.0, 1.0, 9)])
    assert viewing_direction([0.0, WALL_Y], seen_from) == pytest.approx(-math.pi / 2)
    mirrored = seen_from * [1.0, -1.0]
    assert viewing_direction([0.0, -WALL_Y], mirrored) == pytest.approx(math.pi / 2)
    assert viewing_direction([0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]]) is None


def test_the_demo_drive_with_three_known_marks_places_the_others_without_a_conflict():
    """The lab shuttle with W1, G1, M1 known (the issue's first case, shortened): a false
    wang-two-bar find on the outlet in the frame that also sees W1 no longer stops the survey."""
    drive = simulate_drive(12.0, 10.0, seed=0)
    truth = drive.mark_map()
    known = MarkMap(tuple(m for m in truth.marks if m.id in ("W1", "G1", "M1")))
    result = vl.survey(_frames(drive), known, camera=drive.camera, odometry=drive.odometry)
    assert {m.id for m in result.marks if m.known} <= {"W1", "G1", "M1"}
    found = [_nearest(truth, m) for m in result.placed]
    assert found, result.summary()
    assert {r.id for r, _ in found} <= {"S1", "O1"}
    assert max(e for _, e in found) <= 0.05


def _frame_of(bearings) -> Sightings:
    n = len(bearings)
    return Sightings(
        ("a",) * n,
        np.zeros((n, 2)),
        np.asarray(bearings, dtype=float),
        np.full(n, np.nan),
        np.zeros((n, n), dtype=bool),
    )


def test_two_detections_of_one_frame_on_one_mark_keep_one_and_count_the_other():
    # followed marks 1 (four frames) and 2 (a fragment) are both the known mark K, and both
    # are seen in frame 2; new marks 3 and 4 are one mark, seen together in frame 3
    followed = [
        FollowedFrame([(0, 1)], _frame_of([0.1])),
        FollowedFrame([(0, 1)], _frame_of([0.1])),
        FollowedFrame([(0, 2), (1, 1)], _frame_of([0.3, 0.1])),
        FollowedFrame([(0, 1), (1, 3), (2, 4)], _frame_of([0.1, 0.5, 0.52])),
    ]
    keys = {1: KnownKey("K"), 2: KnownKey("K"), 3: NewKey(3), 4: NewKey(3)}
    sightings, names, dropped = keyed_sightings(followed, keys, {"K"})
    marks_by_frame = [(s.frame, s.mark) for s in sightings]
    assert len(marks_by_frame) == len(set(marks_by_frame))
    assert [(d.frame, d.mark, d.detection, d.kept) for d in dropped] == [
        (2, "K", 0, 1),
        (3, "N1", 2, 1),
    ]
    assert all(d.reason is DropReason.CONFLICT for d in dropped)
    kept = next(s for s in sightings if s.frame == 2)
    assert kept.bearing == pytest.approx(0.1)
    assert names == {NewKey(3): "N1"}


def test_a_frame_without_ranges_gives_sightings_without_one():
    assert all(math.isnan(v) for v in detection_range(_frame_of([0.1]), 0))
    with pytest.raises(ValueError, match="range_sigma_m"):
        Sighting(0, "A", "a", 0.1, None, range_m=2.0)
    with pytest.raises(ValueError, match="range_m"):
        Sighting(0, "A", "a", 0.1, None, range_m=-1.0, range_sigma_m=0.1)


def _truth_sightings(drive, rng, range_noise=None) -> list[Sighting]:
    """Every mark in view of every frame as the truth has it: bearing and elevation with 0.1°
    of noise, and the horizontal range with ``range_noise`` (a fraction)."""
    cam = drive.camera
    marks = drive.mark_map().marks
    xyz = np.array([[m.x, m.y, m.height] for m in marks])
    out = []
    for k, (x, y, h) in enumerate(drive.truth):
        c, s = math.cos(h), math.sin(h)
        dx, dy = xyz[:, 0] - x, xyz[:, 1] - y
        uv = cam.project(
            np.column_stack([c * dx + s * dy, -s * dx + c * dy, xyz[:, 2]]),
            height=cam.mount_height,
        )
        inside = np.isfinite(uv).all(axis=1)
        inside[inside] &= (uv[inside] >= 0).all(axis=1) & (uv[inside, 0] < cam.width)
        inside[inside] &= uv[inside, 1] < cam.height
        for j in np.flatnonzero(inside):
            m = marks[j]
            rho = math.hypot(dx[j], dy[j])
            dz = m.height - cam.mount_height
            ranged = {}
            if range_noise is not None:
                ranged = {
                    "range_m": rho * (1 + range_noise * rng.normal()),
                    "range_sigma_m": range_noise * rho,
                }
            out.append(
                Sighting(
                    k,
                    m.id,
                    m.target,
                    math.atan2(dy[j], dx[j]) - h + rng.normal(0, math.radians(0.1)),
                    math.atan2(dz, rho) + rng.normal(0, math.radians(0.1)),
                    **ranged,
                )
            )
    return out


def test_ranges_set_the_scale_that_bearings_leave_to_an_odometry_reading_3_percent_long():
    drive = aisle_drive(
        aisle_scene(14, heights="equal"), AislePath(reverse_s=6.0), fps=10.0, camera_height=0.8
    )
    truth = drive.mark_map()
    prior = _start(drive, 0.1, 2.0)
    errors = {}
    for label, noise in (("bearings", None), ("ranges", 0.02)):
        sightings = _truth_sightings(drive, np.random.default_rng(3), noise)
        result = estimate_map(
            drive.stamps, drive.odometry, sightings, None, prior=prior, camera=drive.camera
        )
        errors[label] = [
            math.hypot(m.x - truth.get(m.id).x, m.y - truth.get(m.id).y)
            for m in result.placed
            if m.parallax >= math.radians(10)
        ]
        assert len(errors[label]) >= 8
    assert np.median(errors["bearings"]) >= 0.08  # the odometry's scale, unobserved
    assert max(errors["ranges"]) <= 0.07 and np.median(errors["ranges"]) <= 0.035
