"""Surveying the map from a drive: which mark each detection is, and every new mark placed by
bearing-only mapping.

It sits above :mod:`vislandmark.pose` and below the applications. The front-end, from a drive's
detections to its sightings, in the order a survey uses it:

:mod:`~vislandmark.mapping.frontend`
    :func:`survey_detections`, its entry: the detections of every frame to the map.
:mod:`~vislandmark.mapping.following`
    :func:`~vislandmark.mapping.following.follow`: detections followed from frame to frame,
    one followed mark per object.
:mod:`~vislandmark.mapping.placing`
    Which followed marks are known marks: by the drive's own map joined to the known one, or
    by a :class:`~vislandmark.tracking.Tracker` over the known marks; and the poses to cast rays
    from.
:mod:`~vislandmark.mapping.grouping`
    Which mark each followed mark is, by where its rays meet: a known mark, or a new one (one
    for followed marks that are one mark seen again).
:mod:`~vislandmark.mapping.keys`
    :class:`~vislandmark.mapping.keys.KnownKey` and :class:`~vislandmark.mapping.keys.NewKey`,
    known and new marks told apart by type; the sightings under their marks' ids (``N1``,
    ``N2``, ... for new marks).
:mod:`~vislandmark.mapping.merging`
    New marks the solve placed at one place, never seen together, merged.

The back-end, from the sightings to the map:

:mod:`~vislandmark.mapping.sightings`
    :class:`Sighting`: one detection of one physical mark in one frame, the input.
:mod:`~vislandmark.mapping.anchor`
    Where the drive starts on the map when no start pose is given.
:mod:`~vislandmark.mapping.triangulation`
    :func:`triangulate`: a new mark's first position from its rays, and its :func:`parallax`.
:mod:`~vislandmark.mapping.factors`, :mod:`~vislandmark.mapping.solver`,
:mod:`~vislandmark.mapping.graph`
    The factor graph (GTSAM, the ``survey`` extra), Levenberg-Marquardt and the marginals.
:mod:`~vislandmark.mapping.estimate`
    :func:`estimate_map`, the entry.
:mod:`~vislandmark.mapping.joining`
    :func:`join`: which placed marks are known marks, by joint compatibility of the maps.
:mod:`~vislandmark.mapping.reasons`, :mod:`~vislandmark.mapping.result`
    :class:`LeftOutReason`, why a mark is left out, as a code; :class:`SurveyResult`: the new
    map, each mark's estimate and evidence, the report.
:mod:`~vislandmark.mapping.figure`
    :func:`plot_survey`: the path and the marks with their error ellipses (the ``plot`` extra).

The odometry between frames and its errors (noise, heading drift and scale) are
:mod:`~vislandmark.tracking.motion`'s, shared with the tracker.

``import vislandmark.mapping`` needs neither GTSAM nor matplotlib; :func:`estimate_map` and the
figure import them when called.
"""

from .estimate import estimate_map
from .figure import plot_survey, save_survey_plot
from .frontend import survey_detections
from .joining import Joining, join
from .reasons import LeftOutReason
from .result import LeftOut, MarkEstimate, Outlier, SurveyResult
from .sightings import Sighting
from .triangulation import MAX_RANGE, MIN_PARALLAX, Triangulation, parallax, triangulate

__all__ = [
    "MAX_RANGE",
    "MIN_PARALLAX",
    "Joining",
    "LeftOut",
    "LeftOutReason",
    "MarkEstimate",
    "Outlier",
    "Sighting",
    "SurveyResult",
    "Triangulation",
    "estimate_map",
    "join",
    "parallax",
    "plot_survey",
    "save_survey_plot",
    "survey_detections",
    "triangulate",
]
