"""Which followed marks are known marks, before the rays are grouped, and the poses to cast
the rays from.

With a start pose the drive is dead-reckoned from it, and the known marks are found by joining
the drive's own map (every followed mark placed by the graph without the known marks) to the
known one (:func:`joined_known`, by :func:`~vislandmark.mapping.join`), round by round, the
known marks paired in one round holding the map in the next. Without one, a
:class:`~vislandmark.tracking.Tracker` over the known marks places the drive and names the known
marks it uses (:func:`tracked_known`).
"""

from __future__ import annotations

import numpy as np

from ..pose import MarkMap
from ..tracking import AssociationModel, Tracker
from ..tracking.motion import propagate, step
from .following import FollowedFrame
from .joining import join
from .keys import KnownKey, NewKey, keyed_sightings

JOIN_ROUNDS = 4
"""Most rounds of joining the drive's map to the known one (:func:`joined_known`)."""

UNMAPPED_RATE = 2.0
"""Detections per frame of marks off the known map, expected by the tracker that places the
drive without a prior: a survey's map is incomplete by design, and a tracker that took every
mark off it for a rare false find would place the drive where the known marks' pattern
repeats among the unknown ones."""


def joined_known(
    followed: list[FollowedFrame], solve, known: MarkMap, taken
) -> dict[int, KnownKey]:
    """Per followed id, the known mark :func:`~vislandmark.mapping.join` pairs its placed mark
    with, round by round.

    Each round places every followed mark not yet paired as its own new mark, with the known
    marks paired so far held at their places, and joins the placed map to the known marks not
    yet paired. The pairs that stand are kept; while some known mark fits more than one placed
    mark and the round paired others, the next round solves again with them, which corrects
    the odometry's scale and drift that made the placed marks' places uncertain (at most
    :data:`JOIN_ROUNDS` rounds).

    Parameters
    ----------
    followed : list of FollowedFrame
    solve : callable
        ``solve(sightings, known)``: the drive's map of those sightings (a
        :class:`SurveyResult`).
    known : MarkMap
    taken : collection of str
        The known map's ids.

    Returns
    -------
    dict of int to KnownKey

    Raises
    ------
    ValueError
        A known mark still fits more than one placed mark when no round pairs another.
    """
    ids = sorted({tid for kept, _ in followed for _, tid in kept})
    fixed: dict[int, KnownKey] = {}
    for _ in range(JOIN_ROUNDS):
        keys = {tid: fixed.get(tid, NewKey(tid)) for tid in ids}
        sightings, names, _ = keyed_sightings(followed, keys, taken)
        paired = {key.id for key in fixed.values()}
        held = MarkMap(tuple(m for m in known.marks if m.id in paired))
        local = solve(sightings, held if held.marks else None)
        rest = MarkMap(tuple(m for m in known.marks if m.id not in paired))
        joining = join(local.placed, local.placed_covariance, rest)
        found = {
            key.first: KnownKey(joining.pairs[name])
            for key, name in names.items()
            if name in joining.pairs
        }
        fixed.update(found)
        if not joining.ambiguous:
            return fixed
        if not found:
            break
    raise ValueError(
        f"the known marks {', '.join(joining.ambiguous)} each fit more than one of the "
        "marks the drive saw (marks of one target repeat within the start pose's "
        "uncertainty): give the start pose's std tighter, or more known marks"
    )


def tracked_known(
    seen,
    stamps,
    steps,
    followed: list[FollowedFrame],
    known: MarkMap,
    camera,
    odometry,
    sigma,
    recognized,
) -> tuple[np.ndarray, dict[int, KnownKey]]:
    """A pose per frame to cast rays from, and the known mark each followed mark was used as,
    when no start pose is given.

    A :class:`~vislandmark.tracking.Tracker` over the known marks, started from the frames,
    expecting marks off the map (:data:`UNMAPPED_RATE`); its claimed poses, and between them
    the odometry's dead reckoning (backwards before the first).

    Parameters
    ----------
    seen : sequence of (Camera, sequence of Detection)
        Per frame, the camera fitted to it and its detections.
    stamps : sequence of float
        Seconds.
    steps : ndarray, shape (N - 1, 2)
        The odometry's (d metres, dturn radians) between frames.
    followed : list of FollowedFrame
    known : MarkMap
    camera : Camera
    odometry : Odometry
    sigma : float
        Bearing noise, radians.
    recognized : sequence of str
        The targets the recognizer looks for.

    Returns
    -------
    poses : ndarray, shape (N, 3)
    fixed : dict of int to KnownKey
        Per followed id, the known mark the tracker used its detections as most.

    Raises
    ------
    ValueError
        The tracker never claims a pose.
    """
    tracker = Tracker(
        known,
        camera,
        odometry=odometry,
        model=AssociationModel(sigma=sigma, false_rate=UNMAPPED_RATE),
        recognized=recognized,
    )
    claimed: list = [None] * len(stamps)
    used = []
    for k, ((cam, detections), stamp) in enumerate(zip(seen, stamps)):
        rec = tracker.step(detections, stamp, frame=k, camera=cam)
        claimed[k] = None if rec.pose is None else rec.pose.vector
        used.append({i: m.id for i, m in enumerate(rec.marks) if m is not None})
    return _filled(claimed, steps), _most_used(followed, used)


def _filled(claimed: list, steps: np.ndarray) -> np.ndarray:
    """Every frame's pose: the claimed ones, dead reckoning from the last claimed between
    them, and backwards from the first before it.

    Raises
    ------
    ValueError
        No pose is claimed.
    """
    first = next((k for k, p in enumerate(claimed) if p is not None), None)
    if first is None:
        raise ValueError("the known marks never fix the vehicle's pose in this drive: give --prior")
    poses = np.empty((len(claimed), 3))
    poses[first] = claimed[first]
    for k in range(first + 1, len(claimed)):
        poses[k] = claimed[k] if claimed[k] is not None else step(poses[k - 1], *steps[k - 1])
    if first > 0:
        poses[:first] = propagate(poses[first], *steps[:first].T, 0.0, 0.0, backwards=True)
    return poses


def _most_used(followed: list[FollowedFrame], used: list[dict]) -> dict[int, KnownKey]:
    """Per followed id, the known mark its detections were used as most (``used``: per frame,
    detection index -> known id)."""
    votes: dict[int, dict[str, int]] = {}
    for k, (kept, _) in enumerate(followed):
        for i, tid in kept:
            if i in used[k]:
                v = votes.setdefault(tid, {})
                v[used[k][i]] = v.get(used[k][i], 0) + 1
    return {tid: KnownKey(max(v, key=v.get)) for tid, v in votes.items()}
