"""Survey the map from a drive: frames in, every mark the drive saw placed, with its std.

:func:`survey` runs each frame through the recognizer, then associates its detections:

1. every detection is followed from frame to frame (:class:`~vislandmark.pose.tracks.Tracks`):
   each followed mark is one physical mark while it stays in view, and two targets firing on
   one place (two features of one card) are one mark, of one target;
2. which followed marks are known marks: with a start pose, every followed mark is placed
   by the factor graph (:func:`~vislandmark.mapping.estimate_map`) without the known marks,
   and that map is joined to the known one by joint compatibility
   (:func:`~vislandmark.mapping.join`, which refuses known marks that fit more than one
   followed mark); without one, a :class:`~vislandmark.pose.Tracker` over the known marks
   places the drive and names the known marks it uses;
3. a followed mark whose rays meet near a known mark of its target is that mark; followed
   marks of one target whose rays meet at one place and that are never seen in one frame
   together are one mark seen again after a gap (a loop).

The sightings then go to :func:`~vislandmark.mapping.estimate_map`, the factor graph of every
pose and every new mark (GTSAM, the ``survey`` extra). Its poses replace the first ones and
step 3 is made again (the graph solved again if that changes anything); marks it places at
one place that were never seen together are merged, so that each physical mark is one map
mark.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable

import numpy as np

from .._validate import check_type
from ..mapping import Sighting, SurveyResult, estimate_map, join, triangulate
from ..mapping.estimate import RELATIVE_TOLERANCE
from ..pose import DEFAULT_SIGMA, Camera, MarkMap, Pose
from ..pose.tracks import Tracks
from ..recognition import Recognizer
from ..sources import MAX_PIXELS
from ..sources.bags import read_odometry
from ..targets import builtin_targets
from ..tracking import AssociationModel, Tracker
from ..tracking.motion import Odometry, frame_increments, propagate, step
from ..tracking.sightings import Sightings
from .track import fitted_frames, map_targets

MERGE_DISTANCE = 0.25
"""Followed marks of one target whose rays meet within this (metres) are one mark, when they
were never seen in one frame together."""

PLACED_MERGE = 0.10
"""Placed marks of one target within this (metres) after the solve, never seen together, are
one mark: the graph is solved again with them merged."""

UNMAPPED_RATE = 2.0
"""Detections per frame of marks off the known map, expected by the tracker that places the
drive without a prior: a survey's map is incomplete by design, and a tracker that took every
mark off it for a rare false find would place the drive where the known marks' pattern
repeats among the unknown ones."""

JOIN_TOLERANCE = 1e-3
"""The relative decrease of the cost at which the solve of the drive's map without the known
marks stops: that map only decides which placed marks are known ones (without them the
odometry's drift is barely observed, and Levenberg-Marquardt crawls along it), and every pose
and mark is solved again with them."""

NEW_PREFIX = "N"
"""Ids of the marks a survey places: N1, N2, ... (a known id is never reused)."""


def survey(
    frames,
    known: MarkMap | None = None,
    *,
    camera: Camera | None = None,
    recognizer: Recognizer | None = None,
    targets=None,
    odometry: Odometry | str | os.PathLike | None = None,
    prior: Pose | None = None,
    sigma: float = DEFAULT_SIGMA,
    topic: str | None = None,
    max_pixels: int = MAX_PIXELS,
    on_note: Callable[[str], None] | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> SurveyResult:
    """Survey the marks a drive sees: the map of the known marks and of every new one.

    Parameters
    ----------
    frames : iterable of CapturedFrame, or str or path
        A source, or a bag, video, folder or pattern to open (as for
        :func:`~vislandmark.apps.track.track`).
    known : MarkMap, optional
        The marks already surveyed (written unchanged; their ``std`` holds them by a prior).
        May be None or empty when ``prior`` is given.
    camera : Camera, keyword only
        Default :meth:`Camera.thesis`; its ``mount_height`` lets elevations place heights.
    recognizer : Recognizer, keyword only
        Default: the recognizer of ``targets``.
    targets : sequence of Target, keyword only
        The targets to look for; default every built-in one (the known map's targets must be
        among them).
    odometry : Odometry, str or path, keyword only
        Required: the survey's graph joins the frames by it.
    prior : Pose, keyword only
        The first frame's pose with its covariance.
    sigma : float, keyword only
        Bearing noise, radians.
    topic, max_pixels : keyword only
        As for :func:`~vislandmark.apps.track.track`.
    on_note : callable, keyword only
        Called with one-line messages (a camera rescaled); default :func:`warnings.warn`.
    on_frame : callable, keyword only
        Called with each frame's index as it is recognised (for a progress bar).

    Returns
    -------
    SurveyResult
        ``.map`` the surveyed map (known marks unchanged, new ones ``N1``, ``N2``, ... with
        ``std`` and ``seen``), ``.summary()`` the report, ``.to_json()`` its JSON.

    Raises
    ------
    ValueError
        No odometry, no prior and no known mark, a frame of another aspect ratio, a known
        mark's target the recognizer does not look for.
    """
    known = MarkMap(()) if known is None else check_type(known, "known", MarkMap)
    camera = Camera.thesis() if camera is None else check_type(camera, "camera", Camera)
    check_type(prior, "prior", Pose, optional=True)
    if isinstance(odometry, (str, os.PathLike)):
        odometry = read_odometry(odometry)
    if odometry is None:
        raise ValueError("a survey needs the drive's odometry (--odom-topic or --odom-csv)")
    if prior is None and not known.marks:
        raise ValueError("a survey needs a start pose (--prior) or known marks (--known)")
    if recognizer is None:
        chosen = list(targets) if targets is not None else None
        if known.marks:
            map_targets(known, chosen)
        recognizer = Recognizer(
            chosen if chosen is not None else builtin_targets(),
            pixel_aspect=camera.fy / camera.fx,
        )
    recognized = [t.name for t in recognizer.targets]
    note = on_note if on_note is not None else (lambda m: warnings.warn(m, stacklevel=5))
    stamps, seen = _recognize(frames, recognizer, camera, topic, max_pixels, note, on_frame)
    if not stamps:
        raise ValueError("the drive holds no frame")
    preferred = {m.target for m in known.marks}
    _, d, dturn = frame_increments(stamps, odometry)
    steps = np.column_stack([d, dturn])
    followed = _followed(seen, steps, sigma, recognized, preferred)
    taken = {m.id for m in known.marks}

    def solve(sightings, marks, tolerance=RELATIVE_TOLERANCE):
        return estimate_map(
            stamps,
            steps,
            sightings,
            marks,
            prior=prior,
            camera=camera,
            sigma=sigma,
            tolerance=tolerance,
        )

    if prior is not None:
        fixed = {}
        if known.marks:
            alone = {tid: f"m{tid}" for kept, _ in followed for _, tid in kept}
            local, names = _sightings_of(followed, alone, taken)
            fixed = _joined(alone, names, solve(local, None, JOIN_TOLERANCE), known)
        poses = np.vstack([prior.vector, propagate(prior.vector, d, dturn, 0.0, 0.0)])
    else:
        poses, fixed = _located(
            seen, stamps, steps, followed, known, camera, odometry, sigma, recognized
        )
    keys = _identify(followed, poses, known, sigma, fixed)
    sightings, _ = _sightings_of(followed, keys, taken)
    result = solve(sightings, known)
    again = _identify(followed, result.poses, known, sigma, fixed)
    if again != keys:
        sightings, _ = _sightings_of(followed, again, taken)
        result = solve(sightings, known)
    merged = _merge_placed(result, sightings)
    return result if merged is None else solve(merged, known)


def _recognize(frames, recognizer, camera, topic, max_pixels, note, on_frame):
    """(stamps, per frame (camera, detections)) of every frame of the source."""
    stamps, seen = [], []
    for frame, fitted in fitted_frames(
        frames, camera, topic=topic, max_pixels=max_pixels, note=note
    ):
        stamps.append(frame.timestamp)
        seen.append((fitted, tuple(recognizer.recognize(frame.image).detections)))
        if on_frame is not None:
            on_frame(frame.index)
    return stamps, seen


def _followed(seen, steps, sigma, recognized, preferred):
    """Every detection of a recognised target followed from frame to frame, one per object:
    per frame, ((detection index, object id), ...) and the frame's sightings.

    Detections that are one object (two targets firing on one card) join their followed
    marks into one object, which keeps one target: one of ``preferred`` (the known map's)
    when it has one, else the one it was seen as most often; its other detections are left
    out."""
    follow = Tracks(AssociationModel(sigma=sigma))
    parent: dict[int, int] = {}

    def root(t: int) -> int:
        while parent.setdefault(t, t) != t:
            t = parent[t]
        return t

    frames = []
    for k, (cam, detections) in enumerate(seen):
        obs = Sightings.from_detections(detections, cam)
        ids = follow.step(obs, (0.0, 0.0) if k == 0 else tuple(steps[k - 1]))
        mine = [i for i in range(len(obs)) if obs.targets[i] in recognized]
        for a in mine:
            for b in mine:
                if a < b and obs.conflicts[a, b]:
                    parent[root(ids[b])] = root(ids[a])
        frames.append((mine, ids, obs))
    counts: dict[int, dict[str, int]] = {}
    for mine, ids, obs in frames:
        for i in mine:
            c = counts.setdefault(root(ids[i]), {})
            c[obs.targets[i]] = c.get(obs.targets[i], 0) + 1
    target = {g: max(c, key=lambda t: (t in preferred, c[t])) for g, c in counts.items()}
    out = []
    for mine, ids, obs in frames:
        kept: dict[int, int] = {}
        for i in mine:
            g = root(ids[i])
            if obs.targets[i] == target[g] and g not in kept:
                kept[g] = i
        out.append((sorted((i, g) for g, i in kept.items()), obs))
    return out


def _located(seen, stamps, steps, followed, known, camera, odometry, sigma, recognized):
    """A pose per frame to cast rays from, and the known mark each detection was used as,
    when no start pose is given.

    A :class:`~vislandmark.pose.Tracker` over the known marks, started from the frames,
    expecting marks off the map (:data:`UNMAPPED_RATE`); its claimed poses, and between them
    the odometry's dead reckoning (backwards before the first).

    Returns
    -------
    poses : ndarray, shape (N, 3)
    fixed : dict of int to str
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
    first = next((k for k, p in enumerate(claimed) if p is not None), None)
    if first is None:
        raise ValueError("the known marks never fix the vehicle's pose in this drive: give --prior")
    poses = np.empty((len(stamps), 3))
    poses[first] = claimed[first]
    for k in range(first + 1, len(stamps)):
        poses[k] = claimed[k] if claimed[k] is not None else step(poses[k - 1], *steps[k - 1])
    if first > 0:
        poses[:first] = propagate(poses[first], *steps[:first].T, 0.0, 0.0, backwards=True)
    votes: dict[int, dict[str, int]] = {}
    for k, (kept, _) in enumerate(followed):
        for i, tid in kept:
            if i in used[k]:
                v = votes.setdefault(tid, {})
                v[used[k][i]] = v.get(used[k][i], 0) + 1
    return poses, {tid: max(v, key=v.get) for tid, v in votes.items()}


def _joined(keys, names, local: SurveyResult, known: MarkMap) -> dict[int, str]:
    """Per followed id, the known mark :func:`~vislandmark.mapping.join` pairs its placed
    mark in ``local`` with (the drive's map without the known marks; ``keys`` the followed
    ids' keys, renamed by ``names``).

    Raises
    ------
    ValueError
        A known mark fits more than one placed mark.
    """
    joining = join(local.placed, local.placed_covariance, known)
    if joining.ambiguous:
        raise ValueError(
            f"the known marks {', '.join(joining.ambiguous)} each fit more than one of the "
            "marks the drive saw (marks of one target repeat within the start pose's "
            "uncertainty): give the start pose's std tighter, or more known marks"
        )
    return {
        tid: joining.pairs[names[key]]
        for tid, key in keys.items()
        if names.get(key) in joining.pairs
    }


def _identify(followed, poses, known, sigma, fixed):
    """A map key per followed id: its known mark in ``fixed`` (followed id -> known id), or
    the one of its target near where its rays meet; else
    a new mark, one for followed marks of one target never seen in one frame together whose
    rays, all together, meet at one point (the closest such group; where both have a point of
    their own, within :data:`MERGE_DISTANCE`; a followed mark too short to have one joins only
    the one mark of its target seen so far, if its rays meet it)."""
    rays: dict[int, list] = {}
    frames_of: dict[int, set] = {}
    target_of: dict[int, str] = {}
    for k, (kept, obs) in enumerate(followed):
        for i, tid in kept:
            rays.setdefault(tid, []).append((poses[k, :2], poses[k, 2] + obs.bearing[i]))
            frames_of.setdefault(tid, set()).add(k)
            target_of[tid] = obs.targets[i]
    points = {}
    for tid, r in rays.items():
        fix = triangulate(np.array([o for o, _ in r]), np.array([a for _, a in r]), sigma=sigma)
        if fix.xy is not None:
            points[tid] = fix.xy
    keys: dict[int, str] = {tid: fixed[tid] for tid in rays if tid in fixed}
    seen_as: dict[str, set] = {}
    for tid, key in keys.items():
        seen_as.setdefault(key, set()).update(frames_of[tid])
    for tid, xy in points.items():
        if tid in keys:
            continue
        near = [
            m
            for m in known.marks
            if m.target == target_of[tid] and math.hypot(m.x - xy[0], m.y - xy[1]) < MERGE_DISTANCE
        ]
        if len(near) == 1 and not seen_as.get(near[0].id, set()) & frames_of[tid]:
            keys[tid] = near[0].id
            seen_as.setdefault(near[0].id, set()).update(frames_of[tid])
    groups: list[list[int]] = []
    for tid in sorted(rays, key=lambda t: min(frames_of[t])):
        if tid in keys:
            continue
        best, best_rms = None, math.inf
        same = [g for g in groups if target_of[g[0]] == target_of[tid]]
        if tid not in points and len(same) > 1:
            same = []
        for g in same:
            if any(frames_of[t] & frames_of[tid] for t in g):
                continue
            if tid in points:
                apart = [np.hypot(*(points[t] - points[tid])) for t in g if t in points]
                if apart and min(apart) > MERGE_DISTANCE:
                    continue
            joined = [r for t in (*g, tid) for r in rays[t]]
            fix = triangulate(
                np.array([o for o, _ in joined]), np.array([a for _, a in joined]), sigma=sigma
            )
            if fix.xy is not None and fix.rms < best_rms:
                best, best_rms = g, fix.rms
        if best is None:
            groups.append([tid])
        else:
            best.append(tid)
    for g in groups:
        for tid in g:
            keys[tid] = f"m{g[0]}"
    return keys


def _sightings_of(followed, keys, taken) -> tuple[list[Sighting], dict[str, str]]:
    """The sightings of every followed detection under its key, new keys renamed N1, N2, ...;
    and the new keys' names."""
    out = []
    for k, (kept, obs) in enumerate(followed):
        out += [_sighting(k, keys[tid], obs, i) for i, tid in kept if tid in keys]
    return _renamed(out, taken)


def _sighting(frame: int, mark: str, obs: Sightings, i: int) -> Sighting:
    e = float(obs.elevation[i])
    return Sighting(
        frame, mark, obs.targets[i], float(obs.bearing[i]), e if math.isfinite(e) else None
    )


def _merge_placed(result: SurveyResult, sightings: list[Sighting]) -> list[Sighting] | None:
    """The sightings with placed marks merged that the solve put within :data:`PLACED_MERGE` of
    each other and that were never seen in one frame together; None when none are."""
    placed = [m for m in result.marks if not m.known]
    frames: dict[str, set] = {}
    for s in sightings:
        frames.setdefault(s.mark, set()).add(s.frame)
    rename: dict[str, str] = {}
    for a_i, a in enumerate(placed):
        for b in placed[a_i + 1 :]:
            if a.target != b.target or b.id in rename:
                continue
            close = math.hypot(a.x - b.x, a.y - b.y) < PLACED_MERGE
            if close and not frames.get(a.id, set()) & frames.get(b.id, set()):
                rename[b.id] = rename.get(a.id, a.id)
    if not rename:
        return None
    return [
        Sighting(s.frame, rename.get(s.mark, s.mark), s.target, s.bearing, s.elevation)
        for s in sightings
    ]


def _renamed(sightings: list[Sighting], taken: set[str]) -> tuple[list[Sighting], dict[str, str]]:
    """New marks' keys as N1, N2, ... in the order they are first seen, skipping known ids;
    and the names given."""
    names: dict[str, str] = {}
    n = 0
    out = []
    for s in sightings:
        if s.mark.startswith("m") and s.mark[1:].isdigit():
            if s.mark not in names:
                n += 1
                while f"{NEW_PREFIX}{n}" in taken:
                    n += 1
                names[s.mark] = f"{NEW_PREFIX}{n}"
            s = Sighting(s.frame, names[s.mark], s.target, s.bearing, s.elevation)
        out.append(s)
    return out, names
