"""One pose from bearings to mapped marks (thesis App. A).

The modules, from the pixel to the pose:

:mod:`~vislandmark.pose.camera`
    :class:`Camera`: a detection's pixel to its bearing (and, with ``mount_height``, its
    elevation), a floor point to its pixel.
:mod:`~vislandmark.pose.marks`, :mod:`~vislandmark.pose.index`
    :class:`Mark`, :class:`MarkMap`: where the marks stand, and the map file; the grid that
    finds the marks near a pose.
:mod:`~vislandmark.pose.geometry`
    :class:`Pose` and the sighting model: the bearings and elevations a pose predicts, their
    Jacobians and noise; :data:`DEFAULT_SIGMA`, :data:`DEFAULT_GATE`; the errors
    :class:`DegenerateGeometry`, :class:`InconsistentBearings`.
:mod:`~vislandmark.pose.closed_form`, :mod:`~vislandmark.pose.solvers`
    The pose from three bearings in closed form (:func:`triangulate3`, ToTal), from three or
    more by least squares (:func:`resect`) or from two and a distance
    (:func:`resect_distance`, :func:`distance_from_size`); :mod:`~vislandmark.pose.ranges`
    the measured distances and ranges a resection takes.
:mod:`~vislandmark.pose.prediction`
    :func:`predict_marks`, :func:`pan_to_view`: where a mark will be in view.

The pose through a drive (the odometry, the association, the tracker) is
:mod:`vislandmark.tracking`. :func:`chi2_quantile` is the quantile of the gates and the
residual tests.
"""

from .._stats import chi2_quantile
from .camera import Camera
from .geometry import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    DegenerateGeometry,
    InconsistentBearings,
    Pose,
    wrap_angle,
)
from .marks import Mark, MarkMap
from .prediction import MarkPrediction, pan_to_view, predict_marks
from .solvers import (
    COT_LIMIT,
    DEFAULT_ALPHA,
    MAX_START_TRIPLES,
    MIN_RELATIVE_D,
    distance_from_size,
    resect,
    resect_distance,
    triangulate3,
)

__all__ = [
    "wrap_angle",
    "COT_LIMIT",
    "DEFAULT_ALPHA",
    "DEFAULT_GATE",
    "DEFAULT_SIGMA",
    "MAX_START_TRIPLES",
    "MIN_RELATIVE_D",
    "Camera",
    "DegenerateGeometry",
    "InconsistentBearings",
    "Mark",
    "MarkMap",
    "MarkPrediction",
    "Pose",
    "chi2_quantile",
    "distance_from_size",
    "pan_to_view",
    "predict_marks",
    "resect",
    "resect_distance",
    "triangulate3",
]
