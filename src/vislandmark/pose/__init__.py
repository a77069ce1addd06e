"""The vehicle's pose from bearings to mapped marks (thesis App. A, §7.2).

The modules, in the order a frame's detections flow through them:

:mod:`~vislandmark.pose.camera`
    :class:`Camera`: a detection's pixel to its bearing (and, with ``mount_height``, its
    elevation), a floor point to its pixel.
:mod:`~vislandmark.pose.marks`, :mod:`~vislandmark.pose.index`
    :class:`Mark`, :class:`MarkMap`: where the marks stand, and the map file; the grid that
    finds the marks near a pose.
:mod:`~vislandmark.pose.geometry`
    :class:`Pose` and the bearings and elevations it predicts; :data:`DEFAULT_SIGMA`,
    :data:`DEFAULT_GATE`; the errors :class:`DegenerateGeometry`, :class:`InconsistentBearings`.
:mod:`~vislandmark.pose.sightings`
    One frame's detections as measurements, and which of them are one object.
:mod:`~vislandmark.pose.candidates`, :mod:`~vislandmark.pose.jcbb`,
:mod:`~vislandmark.pose.association`
    The frame associated jointly with the marks predicted in view (:func:`associate`,
    :class:`AssociationModel`); :mod:`~vislandmark.pose.prediction`: :func:`predict_marks`,
    :func:`pan_to_view` for the next frame.
:mod:`~vislandmark.pose.solvers`, :mod:`~vislandmark.pose.hypotheses`
    The pose from three or more bearings (:func:`triangulate3`, :func:`resect`) or two and a
    distance (:func:`resect_distance`, :func:`distance_from_size`); poses proposed from a
    frame and verified against it.
:mod:`~vislandmark.pose.motion`, :mod:`~vislandmark.pose.filter`
    The motion model and the odometry; :class:`PoseFilter`: a pose carried by the odometry and
    updated by the bearings, learning the odometry's drift and scale.
:mod:`~vislandmark.pose.tracker`, :mod:`~vislandmark.pose.records`,
:mod:`~vislandmark.pose.tracks`
    :class:`Tracker`: pose hypotheses through a drive, one :class:`TrackRecord` a frame;
    detections followed from frame to frame.
:mod:`~vislandmark.pose.locate`
    :func:`locate`: one frame's detections to a :class:`Location`, end to end.

:func:`chi2_quantile` is the quantile of the gates and the residual tests.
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
