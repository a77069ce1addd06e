"""Survey the map from a drive: frames in, every mark the drive saw placed, with its std.

:func:`survey` opens the recording, runs each frame through the recognizer and hands the
detections to :func:`~vislandmark.mapping.frontend.survey_detections`, which follows them from
frame to frame, tells the known marks from the new ones, and solves the map (GTSAM, the
``survey`` extra).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable

from .._validate import check_type
from ..mapping import SurveyResult, survey_detections
from ..pose import DEFAULT_SIGMA, Camera, MarkMap, Pose
from ..recognition import Recognizer
from ..sources import MAX_PIXELS
from ..sources.bags import read_odometry
from ..targets import builtin_targets
from ..tracking.motion import Odometry
from ..tracking.sightings import target_sizes
from .track import fitted_frames, map_targets

WARNING_LEVEL = 5
"""The stack level of a note's warning: the caller of :func:`survey`."""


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
    ranges: bool = False,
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
    ranges : bool, keyword only
        Give the graph each detection's range from its target's ``size``: the map's scale
        from the marks' sizes as well (README, *Ranges from the marks' sizes*).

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
    known, camera, odometry = _checked(known, camera, prior, odometry)
    if recognizer is None:
        recognizer = _recognizer(targets, known, camera)
    note = on_note if on_note is not None else _warn
    stamps, seen = _recognize(frames, recognizer, camera, topic, max_pixels, note, on_frame)
    if not stamps:
        raise ValueError("the drive holds no frame")
    return survey_detections(
        stamps,
        seen,
        odometry,
        known,
        camera=camera,
        recognized=[t.name for t in recognizer.targets],
        prior=prior,
        sigma=sigma,
        sizes=target_sizes(recognizer.targets) if ranges else None,
    )


def _checked(known, camera, prior, odometry):
    """The known map (empty when None), the camera (default the thesis'), the odometry (read
    from a file when a path), checked with the prior."""
    known = MarkMap(()) if known is None else check_type(known, "known", MarkMap)
    camera = Camera.thesis() if camera is None else check_type(camera, "camera", Camera)
    check_type(prior, "prior", Pose, optional=True)
    if isinstance(odometry, (str, os.PathLike)):
        odometry = read_odometry(odometry)
    if odometry is None:
        raise ValueError("a survey needs the drive's odometry (--odom-topic or --odom-csv)")
    if prior is None and not known.marks:
        raise ValueError("a survey needs a start pose (--prior) or known marks (--known)")
    return known, camera, odometry


def _recognizer(targets, known: MarkMap, camera: Camera) -> Recognizer:
    """The recognizer of ``targets`` (default every built-in one), checked to hold the known
    map's targets, for the camera's pixel aspect."""
    chosen = list(targets) if targets is not None else None
    if known.marks:
        map_targets(known, chosen)
    return Recognizer(
        chosen if chosen is not None else builtin_targets(),
        pixel_aspect=camera.fy / camera.fx,
    )


def _warn(message: str) -> None:
    warnings.warn(message, stacklevel=WARNING_LEVEL)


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
