"""The survey's estimate: every pose of a drive and every new mark, from all of its sightings.

:func:`estimate_map` is the entry. The estimate is the joint one of a factor graph (GTSAM):

- a ``Pose2`` per frame, tied to the next by the odometry's increment with its covariance and
  the odometry's calibration (heading drift, distance scale) as two more unknowns
  (:mod:`~vislandmark.tracking.motion`, :mod:`~vislandmark.mapping.factors`);
- a ``Point2`` per new mark, and its height when the camera's mount height is known and the
  sightings carry elevations;
- ``BearingFactor2D`` per sighting (Huber's loss), an elevation factor per elevation;
- priors on the known marks (fixed, or their ``std`` from the map) and on the start pose.

Initial values come from the drive itself, grown outwards from an anchor (the start pose
given, or a stretch placed by the known marks, :mod:`~vislandmark.mapping.anchor`): each
stretch is solved, its ends carried on by the corrected odometry to twice the length driven,
and new marks are placed by triangulation (:mod:`~vislandmark.mapping.triangulation`) once
their rays meet with enough parallax. The whole graph is then solved with Huber's loss, the
sightings beyond :data:`~vislandmark.mapping.graph.OUTLIER_GATE` sigma refused (reported),
and solved again with Gaussian noise; the covariances are GTSAM's marginals of that last solve.

A new mark is placed when at least three of its rays meet (within the larger of 3 sigma and 1°,
rms) with a parallax of ``min_parallax`` or more; one more than a third of whose sightings miss
the solved estimate by over 3 sigma is left out as a phantom. Every mark left out is in
``result.left_out`` with its reason.

Bearings tell directions, not distances: without two known marks whose distance apart the
drive sees, the map's scale is the odometry's, and its uncertainty is ``scale_std`` (the prior
of the odometry's scale error), which the marks' std then carry.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .._validate import check_number, check_type
from ..pose import DEFAULT_SIGMA, Camera, MarkMap, Pose
from ..tracking.motion import (
    BIAS_STD,
    DRIFT,
    SCALE_STD,
    SLIP,
    SURVEY_NOISE,
    TURN_SLIP,
    frame_increments,
    increment_covariance,
)
from .result import SurveyResult
from .sightings import tracks_of
from .triangulation import MAX_RANGE, MIN_PARALLAX

LEAST_NOISE = 1e-12
"""The least noise or prior std accepted (radians, rad / m or fraction): none may be zero, or
the graph would be singular."""

LEAST_RANGE = 1e-3
"""The least ``max_range`` accepted, metres."""

TOLERANCE_RANGE = (1e-15, 0.5)
"""The least and greatest ``tolerance`` accepted."""

RELATIVE_TOLERANCE = 1e-7
"""A solve stops when an iteration lowers the cost by less than this fraction of it."""


def estimate_map(
    stamps,
    odometry,
    sightings,
    known: MarkMap | None = None,
    *,
    prior: Pose | None = None,
    camera: Camera | None = None,
    sigma: float = DEFAULT_SIGMA,
    elevation_sigma: float | None = None,
    min_parallax: float = MIN_PARALLAX,
    max_range: float = MAX_RANGE,
    calibrate: bool = True,
    slip: float = SLIP,
    turn_slip: float = TURN_SLIP,
    drift: float = DRIFT,
    bias_std: float = BIAS_STD,
    scale_std: float = SCALE_STD,
    tolerance: float = RELATIVE_TOLERANCE,
) -> SurveyResult:
    """Survey the map from a drive: every frame's pose and every new mark, jointly.

    Parameters
    ----------
    stamps : array_like, shape (N,)
        The frames' stamps, seconds, increasing.
    odometry : OdometryTrack, odometry samples, or array_like of shape (N - 1, 2)
        The odometry (see :func:`~vislandmark.tracking.motion.frame_increments`).
    sightings : sequence of Sighting
        Every detection the association used: frame, mark key, target, bearing, elevation.
    known : MarkMap, optional
        The marks already surveyed; a sighting whose ``mark`` is one of its ids is of that
        mark. Marks with ``std`` are held by a prior of that std, the others fixed.
    prior : Pose, keyword only
        The first frame's pose with its covariance (x, y in metres, heading in radians).
        Without it the known marks must place the drive (two seen within
        :data:`~vislandmark.mapping.anchor.ALIGN_DISTANCE` metres of driving).
    camera : Camera, keyword only
        Its ``mount_height`` (metres) makes the sightings' elevations count; the rest of the
        camera is not used (the bearings are already measured).
    sigma, elevation_sigma : float, keyword only
        Bearing and elevation noise, radians (1 sigma); ``elevation_sigma`` default ``sigma``.
    min_parallax : float, keyword only
        Least parallax to place a new mark, radians (:data:`MIN_PARALLAX`, 5°).
    max_range : float, keyword only
        Farthest a ray may reach its mark, metres.
    calibrate : bool, keyword only
        Estimate the odometry's heading drift and distance scale (True), or take them as 0.
    slip, turn_slip, drift : float, keyword only
        The odometry's random errors: m / sqrt(m), rad / sqrt(rad), rad / sqrt(m).
    bias_std, scale_std : float, keyword only
        Prior std of the heading drift (rad / m) and the distance scale (fraction).
    tolerance : float, keyword only
        A solve stops when an iteration lowers its cost by less than this fraction of it.

    Returns
    -------
    SurveyResult
        Every mark left out is in ``result.left_out`` with its reason (see the module's text).

    Raises
    ------
    TypeError, ValueError
        An argument is of the wrong type or value (named), the sightings disagree with the
        known map or with each other, or neither a prior nor a known mark is given.
    DegenerateGeometry
        The measurements do not fix the drive on the map, or some pose or mark.
    ImportError
        GTSAM is not installed (``pip install 'vislandmark[survey]'``).
    """
    _check_maps(known, prior, camera)
    options = _checked_options(sigma, elevation_sigma, min_parallax, max_range, calibrate)
    stamps, d, dturn = frame_increments(stamps, odometry)
    noise = replace(SURVEY_NOISE, slip=slip, turn_slip=turn_slip, drift=drift)
    cov = increment_covariance(d, dturn, noise)
    prior_std = (bias_std, scale_std)
    return _solved(
        stamps, d, dturn, cov, sightings, known, prior, camera, prior_std, tolerance, options
    )


def _check_maps(known, prior, camera) -> None:
    """Refuse a known map, prior or camera of another type, or a prior whose covariance is not
    positive definite."""
    check_type(known, "known", MarkMap, optional=True)
    check_type(prior, "prior", Pose, optional=True)
    check_type(camera, "camera", Camera, optional=True)
    if prior is None:
        return
    cov = np.asarray(prior.covariance, dtype=float)
    if not np.allclose(cov, cov.T) or np.linalg.eigvalsh((cov + cov.T) / 2).min() <= 0:
        raise ValueError(
            "The parameter `prior` must have a positive definite covariance "
            f"(m^2, m rad, rad^2), got {cov.tolist()}"
        )


def _checked_options(sigma, elevation_sigma, min_parallax, max_range, calibrate) -> dict:
    """The noises, the least parallax, the greatest range and ``calibrate``, checked."""
    sigma = check_number(sigma, "sigma", low=LEAST_NOISE)
    elevation_sigma = (
        sigma
        if elevation_sigma is None
        else check_number(elevation_sigma, "elevation_sigma", low=LEAST_NOISE)
    )
    options = {
        "sigma": sigma,
        "elevation_sigma": elevation_sigma,
        "min_parallax": check_number(min_parallax, "min_parallax", low=0.0, high=math.pi),
        "max_range": check_number(max_range, "max_range", low=LEAST_RANGE),
    }
    check_type(calibrate, "calibrate", bool)
    return {**options, "calibrate": calibrate}


def _solved(stamps, d, dturn, cov, sightings, known, prior, camera, prior_std, tolerance, options):
    """The survey's graph of the checked input, run (``prior_std``: the calibration's prior
    std, rad / m and fraction, checked here)."""
    bias_std, scale_std = prior_std
    prior_std = (
        check_number(bias_std, "bias_std", low=LEAST_NOISE),
        check_number(scale_std, "scale_std", low=LEAST_NOISE),
    )
    tracks = tracks_of(sightings, len(stamps), known)
    if prior is None and not any(t.known for t in tracks):
        raise ValueError(
            "The parameters `prior` and `known` give nothing to place the drive on the map: "
            "give a prior pose, or known marks the drive sees"
        )
    graph = _load_graph()
    survey = graph.SurveyGraph(
        stamps=stamps,
        d=d,
        dturn=dturn,
        covariance=cov,
        tracks=tracks,
        known=known,
        prior=prior,
        mount_height=None if camera is None else camera.mount_height,
        prior_std=prior_std,
        tolerance=check_number(
            tolerance, "tolerance", low=TOLERANCE_RANGE[0], high=TOLERANCE_RANGE[1]
        ),
        **options,
    )
    return survey.run()


def _load_graph():
    """The GTSAM-based part of the survey, imported where it is used, or how to install GTSAM."""
    try:
        from . import graph
    except ImportError as exc:
        if exc.name == "gtsam":
            raise ImportError("the survey needs GTSAM: pip install 'vislandmark[survey]'") from None
        raise
    return graph
