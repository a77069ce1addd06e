"""Surveying the map from a drive: every new mark placed by bearing-only mapping.

It sits above :mod:`vislandmark.pose` and below the applications. The modules, in the order a
survey uses them:

:mod:`~vislandmark.mapping.sightings`
    :class:`Sighting`: one detection of one physical mark in one frame, the input.
:mod:`~vislandmark.mapping.odometry`
    The increments between frames and their errors: noise, heading drift and scale.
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
:mod:`~vislandmark.mapping.result`
    :class:`SurveyResult`: the new map, each mark's estimate and evidence, the report.
:mod:`~vislandmark.mapping.figure`
    :func:`plot_survey`: the path and the marks with their error ellipses (the ``plot`` extra).

``import vislandmark.mapping`` needs neither GTSAM nor matplotlib; :func:`estimate_map` and the
figure import them when called.
"""

from .estimate import estimate_map
from .figure import plot_survey, save_survey_plot
from .joining import Joining, join
from .result import LeftOut, MarkEstimate, Outlier, SurveyResult
from .sightings import Sighting
from .triangulation import MAX_RANGE, MIN_PARALLAX, Triangulation, parallax, triangulate

__all__ = [
    "MAX_RANGE",
    "MIN_PARALLAX",
    "Joining",
    "LeftOut",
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
    "triangulate",
]
