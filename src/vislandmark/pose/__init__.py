"""The vehicle's pose from bearings to mapped marks (thesis App. A, §7.2).

The modules, in the order a bearing flows through them:

:mod:`~vislandmark.pose.camera`
    :class:`Camera`: a detection's pixel to its bearing, a floor point to its pixel.
:mod:`~vislandmark.pose.marks`
    :class:`Mark`, :class:`MarkMap`: where the marks stand, and the map file.
:mod:`~vislandmark.pose.geometry`
    :class:`Pose` and the bearing it predicts to a mark; :data:`DEFAULT_SIGMA`,
    :data:`DEFAULT_GATE`; the errors :class:`DegenerateGeometry`, :class:`InconsistentBearings`.
:mod:`~vislandmark.pose.association`
    :func:`associate` a bearing with a mark from a pose estimate; :func:`predict_marks`,
    :func:`pan_to_view` for the next frame.
:mod:`~vislandmark.pose.solvers`
    The pose from three or more bearings (:func:`triangulate3`, :func:`resect`) or two and a
    distance (:func:`resect_distance`, :func:`distance_from_size`).
:mod:`~vislandmark.pose.filter`
    :class:`PoseFilter`: odometry fused with single bearings through frames with few marks.
:mod:`~vislandmark.pose.locate`
    :func:`locate`: one frame's detections to a :class:`Location`, end to end.

:func:`chi2_quantile` is the quantile of the solvers' residual test.
"""

from ._stats import chi2_quantile
from .association import Association, AssociationModel, associate
from .camera import Camera
from .filter import Innovation, PoseFilter
from .geometry import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    DegenerateGeometry,
    InconsistentBearings,
    Pose,
    wrap_angle,
)
from .locate import Location, locate
from .marks import Mark, MarkMap
from .prediction import MarkPrediction, pan_to_view, predict_marks
from .records import STATES, TrackRecord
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
from .tracker import Tracker

__all__ = [
    "wrap_angle",
    "COT_LIMIT",
    "DEFAULT_ALPHA",
    "DEFAULT_GATE",
    "DEFAULT_SIGMA",
    "MAX_START_TRIPLES",
    "MIN_RELATIVE_D",
    "Association",
    "AssociationModel",
    "Camera",
    "DegenerateGeometry",
    "InconsistentBearings",
    "Innovation",
    "Location",
    "Mark",
    "MarkMap",
    "MarkPrediction",
    "Pose",
    "STATES",
    "TrackRecord",
    "Tracker",
    "PoseFilter",
    "associate",
    "chi2_quantile",
    "distance_from_size",
    "locate",
    "pan_to_view",
    "predict_marks",
    "resect",
    "resect_distance",
    "triangulate3",
]
