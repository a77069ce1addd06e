"""The pose through a drive: the motion and sighting models, the association, the hypotheses,
the filter and the tracker (thesis §7.2).

It sits above :mod:`vislandmark.pose` (one pose from bearings) and below
:mod:`vislandmark.mapping`. The modules, in the order a frame flows through them:

:mod:`~vislandmark.tracking.motion`
    The odometry model: an increment moves a pose, its Jacobians, its noise
    (:class:`MotionNoise`); :class:`Odometry`, :class:`OdometryTrack`.
:mod:`~vislandmark.tracking.sightings`
    One frame's detections as measurements, and which of them are one object.
:mod:`~vislandmark.tracking.candidates`, :mod:`~vislandmark.tracking.score`,
:mod:`~vislandmark.tracking.jcbb`, :mod:`~vislandmark.tracking.association`
    The marks predicted in view, each pairing gated alone; what a pairing and a miss score;
    joint compatibility, branch and bound; the frame associated jointly
    (:func:`associate`, :class:`AssociationModel`).
:mod:`~vislandmark.tracking.proposals`, :mod:`~vislandmark.tracking.search`
    Poses proposed from a frame's triples of detections and elevation pairs, verified; where
    more fit than the hypotheses can carry, coarse candidates carried by the odometry until
    few enough remain (global localisation).
:mod:`~vislandmark.tracking.filter`
    :class:`PoseFilter`: a pose carried by the odometry and updated by the sightings,
    learning the odometry's drift and scale.
:mod:`~vislandmark.tracking.hypothesis_set`, :mod:`~vislandmark.tracking.states`,
:mod:`~vislandmark.tracking.tracker`, :mod:`~vislandmark.tracking.records`
    The pose hypotheses (split, merge, prune), the tracker's states and their transitions,
    :class:`Tracker`, one :class:`TrackRecord` a frame.
:mod:`~vislandmark.tracking.integrity`
    The protection radius of a claimed pose: the hypotheses and one undetected wrong pairing
    (solution separation).
:mod:`~vislandmark.tracking.location`
    :func:`locate`: one frame's detections to a :class:`Location`, end to end.
"""

from .._lazy import lazy_names

LAZY_NAMES = {
    "Association": "association",
    "AssociationModel": "association",
    "associate": "association",
    "Innovation": "filter",
    "PoseFilter": "filter",
    "Location": "location",
    "locate": "location",
    "MotionNoise": "motion",
    "Odometry": "motion",
    "OdometryTrack": "motion",
    "STATES": "records",
    "TrackRecord": "records",
    "Tracker": "tracker",
}
"""Name -> the module of this package that defines it, imported on first use (the sources
need the odometry's type without the tracker)."""

__all__ = sorted(LAZY_NAMES)

__getattr__, __dir__ = lazy_names(__name__, LAZY_NAMES)
