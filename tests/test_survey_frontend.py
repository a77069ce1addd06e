"""The survey's front-end, piece by piece: following, grouping the rays, naming, merging."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from vislandmark.mapping import MarkEstimate, SurveyResult
from vislandmark.mapping.following import MAX_GAP, FollowedFrame, Follower, follow
from vislandmark.mapping.grouping import group_followed
from vislandmark.mapping.keys import KnownKey, NewKey, keyed_sightings
from vislandmark.mapping.merging import merge_placed
from vislandmark.mapping.sightings import Sighting
from vislandmark.pose import Camera, Mark, MarkMap
from vislandmark.tracking.sightings import Sightings

SIGMA = math.radians(0.5)


def _sightings(targets, bearings, elevations=None) -> Sightings:
    n = len(targets)
    return Sightings(
        tuple(targets),
        np.zeros((n, 2)),
        np.asarray(bearings, dtype=float),
        np.full(n, np.nan) if elevations is None else np.asarray(elevations, dtype=float),
        np.zeros((n, n), dtype=bool),
    )


# following


def test_a_detection_that_turns_with_the_vehicle_keeps_its_id_and_another_target_does_not():
    follower = Follower(SIGMA)
    first = follower.step(_sightings(["a", "b"], [0.5, -0.2]), (0.0, 0.0))
    # the vehicle turned left by 0.1 rad: every bearing falls by as much
    second = follower.step(_sightings(["b", "a"], [-0.3, 0.4]), (0.05, 0.1))
    assert second == [first[1], first[0]]
    # a detection of another target at a followed mark's bearing starts a mark of its own
    third = follower.step(_sightings(["c"], [0.4]), (0.05, 0.0))
    assert third[0] not in first


def test_a_bearing_beyond_the_gate_or_a_mark_unseen_too_long_starts_a_new_id():
    follower = Follower(SIGMA)
    (mark,) = follower.step(_sightings(["a"], [0.5]), (0.0, 0.0))
    (jumped,) = follower.step(_sightings(["a"], [0.5 + math.radians(5.0)]), (0.05, 0.0))
    assert jumped != mark
    for _ in range(MAX_GAP - 1):
        follower.step(_sightings([], []), (0.05, 0.0))
    (back,) = follower.step(_sightings(["a"], [0.5 + math.radians(5.0)]), (0.05, 0.0))
    assert back == jumped
    for _ in range(MAX_GAP):
        follower.step(_sightings([], []), (0.05, 0.0))
    (lost,) = follower.step(_sightings(["a"], [0.5 + math.radians(5.0)]), (0.05, 0.0))
    assert lost not in (mark, jumped)


def test_two_targets_on_one_card_are_one_mark_of_the_preferred_or_most_seen_target():
    camera = Camera.thesis()
    u, v = camera.cx + 40.0, camera.cy

    def frame(*targets):
        return camera, [SimpleNamespace(target=t, center=(u + k, v)) for k, t in enumerate(targets)]

    seen = [frame("a", "b"), frame("a", "b"), frame("a"), frame("a", "b")]
    steps = np.zeros((len(seen) - 1, 2))
    for preferred, kept in [(set(), "a"), ({"b"}, "b")]:
        followed = follow(seen, steps, SIGMA, ["a", "b"], preferred)
        ids = {tid for f in followed for _, tid in f.kept}
        assert len(ids) == 1
        targets = {f.sightings.targets[i] for f in followed for i, _ in f.kept}
        assert targets == {kept}
    # a target the recognizer does not look for is not followed
    assert all(not f.kept for f in follow(seen[:1], steps[:0], SIGMA, ["c"], set()))


# grouping the rays


def _drive(n=30, speed=0.15):
    """A drive along +x, heading 0, one frame every ``speed`` metres."""
    return np.column_stack([speed * np.arange(n), np.zeros(n), np.zeros(n)])


def _followed(poses, marks, n) -> list[FollowedFrame]:
    """Per frame, each (followed id, target, (x, y), first frame, last frame) in view."""
    frames = []
    for k in range(n):
        here = [(tid, t, xy) for tid, t, xy, lo, hi in marks if lo <= k <= hi]
        bearings = [
            math.atan2(xy[1] - poses[k, 1], xy[0] - poses[k, 0]) - poses[k, 2] for _, _, xy in here
        ]
        frames.append(
            FollowedFrame(
                [(i, tid) for i, (tid, _, _) in enumerate(here)],
                _sightings([t for _, t, _ in here], bearings),
            )
        )
    return frames


def test_one_mark_followed_twice_is_one_new_mark_and_two_seen_together_are_two():
    poses = _drive()
    apart = _followed(poses, [(0, "a", (2.0, 1.0), 0, 8), (1, "a", (2.0, 1.0), 14, 24)], 30)
    keys = group_followed(apart, poses, MarkMap(()), SIGMA, {})
    assert keys == {0: NewKey(0), 1: NewKey(0)}
    together = _followed(poses, [(0, "a", (2.0, 1.0), 0, 12), (1, "a", (2.3, 1.0), 8, 24)], 30)
    keys = group_followed(together, poses, MarkMap(()), SIGMA, {})
    assert keys == {0: NewKey(0), 1: NewKey(1)}
    # marks of two targets are two marks wherever their rays meet
    other = _followed(poses, [(0, "a", (2.0, 1.0), 0, 8), (1, "b", (2.0, 1.0), 14, 24)], 30)
    assert group_followed(other, poses, MarkMap(()), SIGMA, {}) == {0: NewKey(0), 1: NewKey(1)}


def test_a_followed_mark_at_a_known_mark_of_its_target_is_that_mark_however_it_is_named():
    poses = _drive()
    known = MarkMap((Mark("m1", "a", 2.0, 1.0), Mark("N1", "b", 2.0, 1.02)))
    followed = _followed(poses, [(0, "a", (2.0, 1.0), 0, 8), (1, "a", (2.0, 1.0), 14, 24)], 30)
    keys = group_followed(followed, poses, known, SIGMA, {})
    assert keys == {0: KnownKey("m1"), 1: KnownKey("m1")}
    # a mark already fixed stays as it was fixed
    keys = group_followed(followed, poses, known, SIGMA, {1: KnownKey("Q9")})
    assert keys == {0: KnownKey("m1"), 1: KnownKey("Q9")}


# naming


def test_a_known_mark_named_m1_keeps_its_name_and_new_marks_skip_the_known_ids():
    followed = [
        FollowedFrame([(0, 7), (1, 8)], _sightings(["a", "b"], [0.1, 0.2], [0.05, np.nan])),
        FollowedFrame([(0, 9), (1, 8), (2, 5)], _sightings(["c", "b", "a"], [0.3, 0.4, 0.5])),
    ]
    keys = {7: KnownKey("m1"), 8: NewKey(8), 9: NewKey(9)}
    sightings, names, dropped = keyed_sightings(followed, keys, {"m1", "N1"})
    assert dropped == []
    assert [(s.frame, s.mark, s.target) for s in sightings] == [
        (0, "m1", "a"),
        (0, "N2", "b"),
        (1, "N3", "c"),
        (1, "N2", "b"),
    ]
    assert names == {NewKey(8): "N2", NewKey(9): "N3"}
    assert sightings[0].elevation == pytest.approx(0.05) and sightings[1].elevation is None
    assert sightings[2].bearing == pytest.approx(0.3)


# merging


def _result(placed) -> SurveyResult:
    marks = tuple(
        MarkEstimate(i, t, x, y, None, np.eye(2) * 1e-4, None, 0.5, tuple(frames))
        for i, t, x, y, frames in placed
    )
    return SurveyResult(
        map=MarkMap(()),
        marks=marks,
        left_out=(),
        outliers=(),
        stamps=np.zeros(1),
        poses=np.zeros((1, 3)),
        pose_covariances=np.zeros((1, 3, 3)),
        calibration=None,
        sigma=SIGMA,
        elevation_sigma=SIGMA,
        min_parallax=0.1,
        iterations=0,
    )


def test_placed_marks_at_one_place_never_seen_together_are_merged_under_the_first_id():
    sightings = [Sighting(f, "N1", "a", 0.1) for f in (0, 1, 2)]
    sightings += [Sighting(f, "N2", "a", 0.2) for f in (10, 11)]
    sightings += [Sighting(f, "N3", "a", 0.3) for f in (20, 21)]
    result = _result(
        [
            ("N1", "a", 2.0, 1.0, (0, 1, 2)),
            ("N2", "a", 2.05, 1.0, (10, 11)),
            ("N3", "a", 2.0, 1.05, (20, 21)),
        ]
    )
    merged = merge_placed(result, sightings)
    assert [s.mark for s in merged] == ["N1"] * 7
    assert [s.bearing for s in merged] == [s.bearing for s in sightings]


def test_placed_marks_seen_together_apart_or_of_two_targets_are_not_merged():
    sightings = [Sighting(f, "N1", "a", 0.1) for f in (0, 1, 2)]
    sightings += [Sighting(f, "N2", "a", 0.2) for f in (2, 3)]
    together = _result([("N1", "a", 2.0, 1.0, (0, 1, 2)), ("N2", "a", 2.05, 1.0, (2, 3))])
    assert merge_placed(together, sightings) is None
    far = _result([("N1", "a", 2.0, 1.0, (0, 1)), ("N2", "a", 2.2, 1.0, (5, 6))])
    assert merge_placed(far, sightings[:2] + [Sighting(5, "N2", "a", 0.2)]) is None
    two = _result([("N1", "a", 2.0, 1.0, (0, 1)), ("N2", "b", 2.0, 1.0, (5, 6))])
    assert merge_placed(two, sightings[:2] + [Sighting(5, "N2", "b", 0.2)]) is None
