"""Simulated drives: frames, true poses and drifting odometry
(:func:`vislandmark.apps.record_drive` writes one as a bag).

:func:`drive_along` drives any scene along any path; :func:`simulate_drive` is the lab drive.
There the vehicle shuttles towards the room's north-east corner, where the lab scene's five marks
hang, and back: forward along one gentle S-curve from 4.3 m to 2.3 m from the corner, then in
reverse along its mirror image, each leg with a smooth start and stop. Its heading follows the
path, so the marks drift across the narrow view and out of it: most frames see one to five marks.
:mod:`vislandmark.synth.aisle` drives along a wall of repeated marks.

Odometry is integrated from the true motion with the errors of a badly calibrated vehicle:

    d_odom     = (1 + scale_error) d + N(0, slip^2 |d|)
    dturn_odom = dturn + heading_drift |d| + N(0, turn_noise^2 |dturn| + drift_noise^2 |d|)

for each increment d (metres, signed, negative in reverse) and dturn (radians) between odometry
samples, starting at (0, 0, 0) in its own frame.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_int, check_number, check_type
from ..pose import Camera, wrap_angle
from ..tracking.motion import Odometry, increments, integrate
from .geometry import camera_pose
from .lab import lab_scene
from .render import render
from .scene import Scene, Viewpoint
from .truth import mark_truth

CORNER = (7.6, 5.6)
"""The point the shuttle heads for, metres: the middle of the lab scene's marks."""

APPROACH = math.radians(221.0)
"""Direction from the corner to the shuttle's path, radians counter-clockwise from +x."""


START_STAMP = 1_700_000_000.0
"""Stamp of the first frame, seconds (a plausible wall-clock time)."""


@dataclass(frozen=True)
class TruthDetection:
    """A detection as a perfect recognizer would report it (:meth:`Drive.truth_detections`).

    Attributes
    ----------
    target : str
    center : (float, float)
        Pixels (u, v).
    box : (float, float, float, float)
        The feature's box, pixels.
    mark : str
        The id of the scene's mark it is.
    """

    target: str
    center: tuple[float, float]
    box: tuple[float, float, float, float]
    mark: str


@dataclass(frozen=True)
class Drive:
    """A simulated drive: frame stamps, true poses, odometry and what renders the frames.

    Attributes
    ----------
    scene : Scene
    stamps : ndarray, shape (N,)
        Frame stamps, seconds.
    truth : ndarray, shape (N, 3)
        True pose at each frame: x, y (metres), heading (radians), map frame.
    odometry : Odometry
        Odometry samples in the odometry's frame (from (0, 0, 0)), at ``odom_rate``.
    odometry_truth : ndarray, shape (M, 3)
        True pose at each odometry sample.
    camera : Camera
        The camera the frames are rendered with: intrinsics, pan and tilt on the vehicle, and
        ``mount_height`` (metres).
    noise : float
        Sensor noise of the frames, reading levels.
    seed : int
    params : dict
        The odometry's error parameters and the path's, as given.
    unmapped : tuple of str
        Ids of the scene's marks that :meth:`mark_map` leaves out (distractors).
    """

    scene: Scene
    stamps: np.ndarray
    truth: np.ndarray
    odometry: Odometry
    odometry_truth: np.ndarray
    camera: Camera = field(
        default_factory=lambda: dataclasses.replace(Camera.thesis(), mount_height=1.0)
    )
    noise: float = 1.0
    seed: int = 0
    params: dict = field(default_factory=dict)
    unmapped: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.stamps)

    @property
    def camera_height(self) -> float:
        """Height of the camera's optical centre above the floor, metres."""
        return float(self.camera.mount_height)

    def mark_map(self):
        """The map of the scene's marks (:meth:`Scene.mark_map`), without :attr:`unmapped`."""
        full = self.scene.mark_map(
            self.scene.name, f"the marks of the simulated drive {self.scene.name!r}"
        )
        if not self.unmapped:
            return full
        return dataclasses.replace(
            full, marks=tuple(m for m in full.marks if m.id not in self.unmapped)
        )

    def view(self, i: int) -> Viewpoint:
        """Where frame ``i`` is taken from."""
        x, y, h = self.truth[i]
        return Viewpoint(float(x), float(y), float(h), self.camera_height, camera=self.camera)

    def truth_detections(self, i: int) -> list[TruthDetection]:
        """What a perfect recognizer reports in frame ``i``, without rendering it.

        One detection per feature of a mapped mark wholly in view, of the mark's target, at
        the projection of the point its target reports (:attr:`FeatureTruth.point`), with the
        feature's box. Marks off the map (:attr:`unmapped`) are included: a distractor is
        seen as its own target.
        """
        view = self.view(i)
        rot, origin = camera_pose(view)
        out = []
        for m in self.scene.marks:
            t = mark_truth(m, rot, origin, self.camera, view)
            if t is None:
                continue
            for f in t.features:
                out.append(TruthDetection(f.target, f.point, f.box, m.id))
        return out

    def image(self, i: int) -> np.ndarray:
        """Frame ``i``, rendered: uint8, (480, 512)."""
        return render(self.scene, self.view(i), noise=self.noise, seed=self.seed + i).image

    def images(self) -> Iterator[np.ndarray]:
        """Every frame in order, rendered as needed."""
        for i in range(len(self)):
            yield self.image(i)

    def pose_errors(self, poses: np.ndarray, frames) -> tuple[np.ndarray, np.ndarray]:
        """Errors of estimated poses against the truth at their frames.

        Parameters
        ----------
        poses : ndarray, shape (K, 3)
            x, y (metres) and heading (radians) per estimate.
        frames : sequence of int
            The frame of each estimate.

        Returns
        -------
        position : ndarray, shape (K,)
            Distance from the true position, metres.
        heading : ndarray, shape (K,)
            Absolute heading difference, radians, wrapped to [0, pi].
        """
        poses = np.asarray(poses, float).reshape(-1, 3)
        truth = self.truth[np.asarray(frames, np.int64)]
        position = np.hypot(*(poses[:, :2] - truth[:, :2]).T)
        return position, np.abs(wrap_angle(poses[:, 2] - truth[:, 2]))

    def dead_reckoning(self) -> np.ndarray:
        """The odometry carried from the first true pose, at the frame stamps, (N, 3) map frame:
        where the vehicle would think it is with odometry alone."""
        odo = np.column_stack([self.odometry.x, self.odometry.y, self.odometry.heading])
        x0, y0, h0 = self.odometry_truth[0]
        c, s = math.cos(h0 - odo[0, 2]), math.sin(h0 - odo[0, 2])
        dx, dy = odo[:, 0] - odo[0, 0], odo[:, 1] - odo[0, 1]
        world = np.column_stack([x0 + c * dx - s * dy, y0 + s * dx + c * dy, odo[:, 2] + h0])
        heading = np.interp(self.stamps, self.odometry.stamp, np.unwrap(world[:, 2]))
        return np.column_stack(
            [
                np.interp(self.stamps, self.odometry.stamp, world[:, 0]),
                np.interp(self.stamps, self.odometry.stamp, world[:, 1]),
                wrap_angle(heading),
            ]
        )


def shuttle_path(t, *, leg: float = 5.0, near: float = 2.3, far: float = 4.3, sway: float = 0.25):
    """True poses of the shuttle at times ``t`` (seconds from the start).

    Parameters
    ----------
    t : array_like
        Seconds.
    leg : float
        Duration of one leg (forward or back), seconds.
    near, far : float
        Distances of the legs' ends from :data:`CORNER`, metres.
    sway : float
        Sideways bulge of the S-curves at mid-leg, metres.

    Returns
    -------
    xy : ndarray, shape (N, 2)
        Positions, metres.
    heading : ndarray, shape (N,)
        Radians (the path's tangent towards the corner: the vehicle reverses on odd legs).
    forward : ndarray of bool, shape (N,)
        True on the forward legs.
    """
    t = np.asarray(t, dtype=float)
    k = np.floor(t / leg).astype(int)
    tau = t / leg - k
    forward = k % 2 == 0
    s = (1 - np.cos(np.pi * tau)) / 2
    u = np.where(forward, s, 1 - s)
    side = np.where(forward, 1.0, -1.0)
    e = np.array([math.cos(APPROACH), math.sin(APPROACH)])
    n = np.array([-e[1], e[0]])
    r = far - (far - near) * u
    lat = side * sway * np.sin(np.pi * u) ** 2
    xy = np.asarray(CORNER) + r[:, None] * e + lat[:, None] * n
    tangent = (
        -(far - near) * e[None, :] + (side * sway * np.pi * np.sin(2 * np.pi * u))[:, None] * n
    )
    return xy, np.arctan2(tangent[:, 1], tangent[:, 0]), forward


def simulate_drive(duration: float = 60.0, fps: float = 25.0, **odometry_errors) -> Drive:
    """A drive along :func:`shuttle_path` through the lab scene, with drifting odometry.

    Parameters
    ----------
    duration : float
        Seconds (60: twelve legs, about 24 m driven).
    fps : float
        Frames per second, 1..120.
    **odometry_errors
        ``scale_error``, ``heading_drift``, ``slip``, ``turn_noise``, ``drift_noise``,
        ``odom_rate``, ``noise``, ``seed`` of :func:`drive_along` (by default, odometry that
        reads 3 % long and turns 3° a metre).

    Returns
    -------
    Drive
    """
    return drive_along(lab_scene("lab")[0], shuttle_path, duration, fps, **odometry_errors)


def drive_along(
    scene: Scene,
    path,
    duration: float,
    fps: float,
    *,
    camera: Camera | None = None,
    scale_error: float = 0.03,
    heading_drift: float = math.radians(3.0),
    slip: float = 0.005,
    turn_noise: float = 0.005,
    drift_noise: float = 0.002,
    odom_rate: float = 50.0,
    noise: float = 1.0,
    seed: int = 0,
    unmapped: tuple[str, ...] = (),
    path_params: dict | None = None,
) -> Drive:
    """A drive through ``scene`` along ``path``, with frames at ``fps`` and drifting odometry.

    Odometry is integrated (:func:`vislandmark.tracking.motion.integrate`) from the true motion
    with the errors of a badly calibrated vehicle:

        d_odom     = (1 + scale_error) d + N(0, slip^2 |d|)
        dturn_odom = dturn + heading_drift |d| + N(0, turn_noise^2 |dturn| + drift_noise^2 |d|)

    for each increment d (metres, signed, negative in reverse) and dturn (radians) between
    odometry samples, starting at (0, 0, 0) in its own frame.

    Parameters
    ----------
    scene : Scene
    path : callable
        ``path(t) -> (xy (N, 2), heading (N,), forward (N,) bool)`` for times t in seconds
        from the start, as :func:`shuttle_path`.
    duration : float
        Seconds, 0.1..3600.
    fps : float
        Frames per second, 1..120.
    camera : Camera, keyword only
        The camera on the vehicle, with its pan, tilt and ``mount_height``; default the
        thesis camera at 1 m, looking ahead.
    scale_error : float, keyword only
        Odometry distance scale error, fraction (0.03: it reads 3 % long), -0.5..0.5.
    heading_drift : float, keyword only
        Odometry heading bias, radians per metre driven in either direction (3°/m default).
    slip : float, keyword only
        Random distance error, m / sqrt(m).
    turn_noise : float, keyword only
        Random turn error, rad / sqrt(rad).
    drift_noise : float, keyword only
        Random heading error per distance, rad / sqrt(m).
    odom_rate : float, keyword only
        Odometry samples per second, 1..1000.
    noise : float, keyword only
        Sensor noise of the frames, reading levels.
    seed : int, keyword only
        Seed of the odometry's noise and of the frames' sensor noise.
    unmapped : tuple of str, keyword only
        Ids of marks to leave off :meth:`Drive.mark_map`.
    path_params : dict, keyword only
        What the path was built with, kept in :attr:`Drive.params`.

    Returns
    -------
    Drive
    """
    duration = check_number(duration, "duration", low=0.1, high=3600.0)
    fps = check_number(fps, "fps", low=1.0, high=120.0)
    odom_rate = check_number(odom_rate, "odom_rate", low=1.0, high=1000.0)
    errors = _checked_errors(scale_error, heading_drift, slip, turn_noise, drift_noise)
    seed = check_int(seed, "seed", low=0)
    check_type(scene, "scene", Scene)
    camera = _vehicle_camera(camera)
    t_frames = np.arange(0.0, duration, 1.0 / fps)
    xy, heading, _ = path(t_frames)
    t_odom = np.arange(0.0, duration + 1.0 / odom_rate, 1.0 / odom_rate)
    oxy, oheading, forward = path(t_odom)
    true_poses = np.column_stack([oxy, oheading])
    odometry = _drifting_odometry(true_poses, forward, START_STAMP + t_odom, seed, **errors)
    return Drive(
        scene,
        START_STAMP + t_frames,
        np.column_stack([xy, heading]),
        odometry,
        true_poses,
        camera=camera,
        noise=noise,
        seed=seed,
        params=dict(duration=duration, fps=fps, **errors, **(path_params or {})),
        unmapped=tuple(unmapped),
    )


def _checked_errors(scale_error, heading_drift, slip, turn_noise, drift_noise) -> dict:
    """The odometry's errors of :func:`drive_along`, checked, by name."""
    for name, value in (("slip", slip), ("turn_noise", turn_noise), ("drift_noise", drift_noise)):
        check_number(value, name, low=0.0)
    return dict(
        scale_error=check_number(scale_error, "scale_error", low=-0.5, high=0.5),
        heading_drift=check_number(heading_drift, "heading_drift"),
        slip=slip,
        turn_noise=turn_noise,
        drift_noise=drift_noise,
    )


def _vehicle_camera(camera: Camera | None) -> Camera:
    """``camera`` checked, or the thesis camera at 1 m looking ahead when it is None."""
    if camera is None:
        camera = dataclasses.replace(Camera.thesis(), mount_height=1.0)
    check_type(camera, "camera", Camera)
    if camera.mount_height is None:
        raise ValueError("The parameter `camera` must have a mount_height (metres) to render from")
    return camera


def _drifting_odometry(
    true_poses: np.ndarray,
    forward: np.ndarray,
    stamps: np.ndarray,
    seed: int,
    *,
    scale_error: float,
    heading_drift: float,
    slip: float,
    turn_noise: float,
    drift_noise: float,
) -> Odometry:
    """The odometry of a drive along ``true_poses`` (x, y metres, heading radians, at
    ``stamps`` seconds, ``forward`` where it drives forward) with the errors of the module's
    model, its noise drawn from ``seed``."""
    step, turn = increments(true_poses, forward)
    rng = np.random.default_rng(seed)
    d = (1 + scale_error) * step + rng.normal(size=step.size) * slip * np.sqrt(np.abs(step))
    dturn = (
        turn
        + heading_drift * np.abs(step)
        + rng.normal(size=turn.size)
        * np.sqrt(turn_noise**2 * np.abs(turn) + drift_noise**2 * np.abs(step))
    )
    odo = integrate((0.0, 0.0, 0.0), d, dturn)
    return Odometry(stamps, odo[:, 0], odo[:, 1], wrap_angle(odo[:, 2]))
