"""The survey of a drive's detections: which physical mark each is, then the map.

:func:`survey_detections` associates each frame's detections with physical marks and solves
the map:

1. every detection is followed from frame to frame (:func:`~vislandmark.mapping.following.
   follow`): each followed mark is one physical mark while it stays in view, and two targets
   firing on one place (two features of one card) are one mark, of one target;
2. which followed marks are known marks (:mod:`~vislandmark.mapping.placing`): with a start
   pose, every followed mark is placed by the factor graph without the known marks, and that
   map is joined to the known one by joint compatibility (:func:`~vislandmark.mapping.join`,
   which refuses known marks that fit more than one followed mark); without one, a
   :class:`~vislandmark.tracking.Tracker` over the known marks places the drive and names the
   known marks it uses;
3. a followed mark whose rays meet near a known mark of its target is that mark; followed
   marks of one target whose rays meet at one place and that are never seen in one frame
   together are one mark seen again after a gap (a loop; :mod:`~vislandmark.mapping.grouping`).

The sightings then go to :func:`~vislandmark.mapping.estimate_map`, the factor graph of every
pose and every new mark (GTSAM, the ``survey`` extra). Its poses replace the first ones and
step 3 is made again (the graph solved again if that changes anything); marks it places at
one place that were never seen together are merged (:mod:`~vislandmark.mapping.merging`), so
that each physical mark is one map mark.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..pose import DEFAULT_SIGMA, Camera, MarkMap, Pose
from ..tracking.motion import frame_increments, propagate
from .estimate import estimate_map
from .following import follow
from .grouping import group_followed
from .keys import keyed_sightings
from .merging import merge_placed
from .placing import joined_known, tracked_known
from .result import SurveyResult

JOIN_TOLERANCE = 1e-3
"""The relative decrease of the cost at which the solve of the drive's map without the known
marks stops: that map only decides which placed marks are known ones (without them the
odometry's drift is barely observed, and Levenberg-Marquardt crawls along it), and every pose
and mark is solved again with them."""


def survey_detections(
    stamps,
    seen,
    odometry,
    known: MarkMap,
    *,
    camera: Camera,
    recognized,
    prior: Pose | None = None,
    sigma: float = DEFAULT_SIGMA,
    sizes=None,
) -> SurveyResult:
    """Survey the marks of a drive's detections: the map of the known marks and of every new
    one.

    Parameters
    ----------
    stamps : sequence of float
        Each frame's stamp, seconds, increasing.
    seen : sequence of (Camera, sequence of Detection)
        Per frame, the camera fitted to it and its detections.
    odometry : Odometry
        The drive's odometry.
    known : MarkMap
        The marks already surveyed (written unchanged); may be empty when ``prior`` is given.
    camera : Camera, keyword only
        Its ``mount_height`` lets elevations place heights.
    recognized : sequence of str, keyword only
        The targets the recognizer looks for: detections of others are left out.
    prior : Pose, keyword only
        The first frame's pose with its covariance.
    sigma : float, keyword only
        Bearing noise, radians.
    sizes : mapping, keyword only
        Target name -> (width, height), metres (:func:`~vislandmark.tracking.sightings.
        target_sizes`): the detections of these targets measure their range from their
        apparent size, which the graph uses (the map's scale); None: bearings alone.

    Returns
    -------
    SurveyResult
        Known marks unchanged, new ones ``N1``, ``N2``, ...

    Raises
    ------
    ValueError
        No prior and the known marks never place the drive, or a known mark fits more than
        one of the marks the drive saw.
    """
    _, d, dturn = frame_increments(stamps, odometry)
    steps = np.column_stack([d, dturn])
    preferred = {m.target for m in known.marks}
    followed = follow(seen, steps, sigma, recognized, preferred, sizes=sizes)
    taken = {m.id for m in known.marks}

    solve = functools.partial(estimate_map, stamps, steps, prior=prior, camera=camera, sigma=sigma)
    if prior is not None:
        fixed = {}
        if known.marks:
            local = functools.partial(solve, tolerance=JOIN_TOLERANCE)
            fixed = joined_known(followed, local, known, taken)
        poses = np.vstack([prior.vector, propagate(prior.vector, d, dturn, 0.0, 0.0)])
    else:
        poses, fixed = tracked_known(
            seen, stamps, steps, followed, known, camera, odometry, sigma, recognized
        )
    keys = group_followed(followed, poses, known, sigma, fixed)
    sightings, _, dropped = keyed_sightings(followed, keys, taken)
    result = solve(sightings, known)
    again = group_followed(followed, result.poses, known, sigma, fixed)
    if again != keys:
        sightings, _, dropped = keyed_sightings(followed, again, taken)
        result = solve(sightings, known)
    merged = merge_placed(result, sightings)
    if merged is not None:
        result = solve(merged, known)
    return dataclasses.replace(result, dropped=tuple(dropped))
