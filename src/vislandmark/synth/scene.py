"""What the simulator draws and what it reports: the scene description and the ground truth.

A :class:`Scene` holds planar surfaces in a room (walls, clutter that is not a mark, and guide
marks) in the world frame: x, y on the floor, z up, metres (ROS REP 103). A :class:`Viewpoint`
places the camera by the vehicle's pose. A rendered :class:`Frame` carries the image and a
:class:`MarkTruth` (with its :class:`FeatureTruth`) for every mark in view.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_int, check_number, check_type
from ..pose import Camera, Mark, MarkMap
from .marks import CLUTTER_KINDS, MARKS, Feature, MarkModel, face_axes

__all__ = [
    "Clutter",
    "FeatureTruth",
    "Frame",
    "Light",
    "MarkInstance",
    "MarkTruth",
    "Placement",
    "Scene",
    "Viewpoint",
    "Wall",
]

ROLL_TOLERANCE = 20.0
"""A feature shows when the mark's roll is within this many degrees of the feature's roll."""

Vec3 = tuple[float, float, float]


# ---------------------------------------------------------------------------------------------
# Scene description


@dataclass(frozen=True)
class Wall:
    """A vertical wall: a textured rectangle facing the room.

    Parameters
    ----------
    centre : (x, y, z)
        Centre of the wall face, metres.
    facing : float
        Horizontal direction the face points to, degrees counter-clockwise from +x.
    width, height : float
        Size, metres.
    reflectance : float
        Mean reflectance, 0..1 (0.30: a mid-gray factory wall).
    texture : float
        Standard deviation of its low-frequency reflectance variation, as a fraction (0.03: 3 %).
    gradient : float
        Linear illumination gradient across the wall, fraction per metre to the right as seen
        facing it, zero at its centre (0.05: 5 % brighter a metre right of the centre). It lights
        the marks and clutter on the wall too.
    seed : int
        Seed of its texture (fixed with the wall, not with the frame).
    """

    centre: Vec3
    facing: float
    width: float
    height: float
    reflectance: float = 0.30
    texture: float = 0.03
    gradient: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        _check_vec3(self.centre, "centre")
        check_number(self.facing, "facing")
        check_number(self.width, "width", low=1e-3)
        check_number(self.height, "height", low=1e-3)
        check_number(self.reflectance, "reflectance", low=0.0, high=1.5)
        check_number(self.texture, "texture", low=0.0, high=0.5)
        check_number(self.gradient, "gradient", low=-1.0, high=1.0)
        check_int(self.seed, "seed", low=0)

    @classmethod
    def between(cls, start, end, *, height: float = 3.0, **kwargs) -> Wall:
        """The wall standing on the floor from ``start`` (x, y) to ``end``, facing to the left of
        the direction start -> end (a room's walls listed counter-clockwise face inwards)."""
        (x0, y0), (x1, y1) = start, end
        length = math.hypot(x1 - x0, y1 - y0)
        facing = math.degrees(math.atan2(y1 - y0, x1 - x0)) + 90.0
        return cls(((x0 + x1) / 2, (y0 + y1) / 2, height / 2), facing, length, height, **kwargs)


@dataclass(frozen=True)
class Clutter:
    """A planar object that is not a mark: a poster, a door, a window, a box face or a line.

    Parameters
    ----------
    kind : {"panel", "poster", "door", "window", "box", "line"}
        What is drawn on it (see :func:`vislandmark.synth.marks.clutter_patches`).
    centre : (x, y, z)
        Centre of its face, metres; on a wall when it lies in the wall's plane.
    facing : float
        Horizontal direction the face points to, degrees counter-clockwise from +x.
    width, height : float
        Size, metres.
    reflectance : float
        Main reflectance, 0..1.
    roll : float
        In-plane rotation, degrees, counter-clockwise as seen facing it.
    seed : int
        Seed of a poster's layout.
    """

    kind: str
    centre: Vec3
    facing: float
    width: float
    height: float
    reflectance: float = 0.5
    roll: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_choice(self.kind, "kind", CLUTTER_KINDS)
        _check_vec3(self.centre, "centre")
        check_number(self.facing, "facing")
        check_number(self.width, "width", low=1e-3)
        check_number(self.height, "height", low=1e-3)
        check_number(self.reflectance, "reflectance", low=0.0, high=1.5)
        check_number(self.roll, "roll")
        check_int(self.seed, "seed", low=0)


@dataclass(frozen=True)
class MarkInstance:
    """One guide mark placed in the scene.

    Parameters
    ----------
    mark : str
        Model name, a key of :data:`MARKS`.
    centre : (x, y, z)
        Centre of the mark's face, metres.
    facing : float
        Horizontal direction its face points to, degrees counter-clockwise from +x.
    roll : float
        In-plane rotation, degrees, counter-clockwise as seen facing the mark (−90: turned 90°
        clockwise).
    id : str
        Identifier in the map; :class:`Scene` names unnamed marks ``"<mark>-<index>"``.
    """

    mark: str
    centre: Vec3
    facing: float
    roll: float = 0.0
    id: str = ""

    def __post_init__(self) -> None:
        check_choice(self.mark, "mark", tuple(MARKS))
        _check_vec3(self.centre, "centre")
        check_number(self.facing, "facing")
        check_number(self.roll, "roll")
        if not isinstance(self.id, str):
            raise TypeError(f"The parameter `id` must be a string, got {self.id!r}")

    @property
    def model(self) -> MarkModel:
        """The mark's model."""
        return MARKS[self.mark]

    def features(self) -> tuple[Feature, ...]:
        """The model's features that show at this mark's roll (within ±20°)."""
        return tuple(
            f for f in self.model.features if _angle_diff(self.roll, f.roll) <= ROLL_TOLERANCE
        )


Placement = MarkInstance


@dataclass(frozen=True)
class Light:
    """A directional light from one side of the marks, as the ceiling lamps of thesis §6.4.3.

    Parameters
    ----------
    side : {"left", "right"}
        Where the light comes from, as seen facing the mark (thesis App. D.4 is ``"right"``).
    strength : float
        k, 0..1: rims of raised marks facing the light are brightened by ``1 + 0.6·k``, those
        facing away darkened by ``1 − 0.6·k``; the shadow beside a raised mark, on the side away
        from the light, multiplies the wall by ``1 − 0.7·k``.
    angle : float
        Degrees between the light and the wall's normal, 0..80: the shadow beside a mark raised
        by d reaches d·tan(angle) from its edge (13 mm for a 6 mm plate at the default 65°, a
        ceiling lamp well to one side).
    """

    side: str = "right"
    strength: float = 0.6
    angle: float = 65.0

    def __post_init__(self) -> None:
        check_choice(self.side, "side", ("left", "right"))
        check_number(self.strength, "strength", low=0.0, high=1.0)
        check_number(self.angle, "angle", low=0.0, high=80.0)


@dataclass(frozen=True)
class Scene:
    """Walls, clutter and marks of a room.

    Parameters
    ----------
    walls : tuple of Wall
    marks : tuple of MarkInstance
        Unnamed marks get the id ``"<mark>-<index>"``; ids must be unique.
    clutter : tuple of Clutter
    floor : float or None
        Reflectance of the floor (the plane z = 0 under the walls), or None for no floor.
    background : float
        Reflectance seen where no surface is (through an open side of the room).
    name : str
    """

    walls: tuple[Wall, ...] = ()
    marks: tuple[MarkInstance, ...] = ()
    clutter: tuple[Clutter, ...] = ()
    floor: float | None = 0.25
    background: float = 0.15
    name: str = ""

    def __post_init__(self) -> None:
        for attr, kind in (("walls", Wall), ("marks", MarkInstance), ("clutter", Clutter)):
            items = tuple(getattr(self, attr))
            for i, item in enumerate(items):
                if not isinstance(item, kind):
                    raise TypeError(
                        f"The parameter `{attr}` must hold {kind.__name__} objects, item {i} is "
                        f"{type(item).__name__}"
                    )
            object.__setattr__(self, attr, items)
        marks = tuple(
            m if m.id else dataclasses.replace(m, id=f"{m.mark}-{i}")
            for i, m in enumerate(self.marks)
        )
        ids = [m.id for m in marks]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"The parameter `marks` has repeated ids: {dup}")
        object.__setattr__(self, "marks", marks)
        if self.floor is not None:
            check_number(self.floor, "floor", low=0.0, high=1.5)
        check_number(self.background, "background", low=0.0, high=1.5)

    def mark_map(self, name: str = "", description: str = "") -> MarkMap:
        """The localisation map of the marks some target recognises.

        Each mark is mapped under the target of its first feature that shows at its roll, at the
        point that target's detections report (:attr:`Feature.point`: the mark's centre, or the
        blackboard's top-left corner; x, y, height, metres) and facing (radians
        counter-clockwise from +x). A mark none
        of whose features shows at its roll has no target that recognises it, so it is not on
        the map.

        Parameters
        ----------
        name, description : str
            Free text of the map.

        Returns
        -------
        MarkMap
            Its marks in the scene's order.
        """
        marks = []
        for m in self.marks:
            feats = m.features()
            if feats:
                marks.append(Mark(m.id, feats[0].target, *_map_position(m, feats[0])))
        return MarkMap(tuple(marks), name, description)


@dataclass(frozen=True)
class Viewpoint:
    """Where the camera is: the vehicle's pose, the camera's height and its mount angles.

    Parameters
    ----------
    x, y : float
        Vehicle (and camera) position on the floor, metres.
    heading : float
        Vehicle heading, radians counter-clockwise from +x.
    height : float
        Camera height above the floor, metres.
    pan, tilt : float or None
        Camera mount angles on the vehicle, radians: pan counter-clockwise (left) positive, tilt
        up positive. None keeps the camera's own; a value replaces it, so ``camera.pan`` and
        ``camera.tilt`` are always the angles used.
    camera : Camera or None
        Intrinsics and distortion; None is :meth:`Camera.thesis`.
    """

    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    height: float = 1.0
    pan: float | None = None
    tilt: float | None = None
    camera: Camera | None = None

    def __post_init__(self) -> None:
        for name in ("x", "y", "heading", "height"):
            check_number(getattr(self, name), name)
        cam = Camera.thesis() if self.camera is None else check_type(self.camera, "camera", Camera)
        changes = {}
        if self.pan is not None:
            changes["pan"] = check_number(self.pan, "pan", low=-math.pi, high=math.pi)
        if self.tilt is not None:
            changes["tilt"] = check_number(self.tilt, "tilt", low=-math.pi / 2, high=math.pi / 2)
        if changes:
            cam = dataclasses.replace(cam, **changes)
        object.__setattr__(self, "camera", cam)
        object.__setattr__(self, "pan", float(cam.pan))
        object.__setattr__(self, "tilt", float(cam.tilt))


# ---------------------------------------------------------------------------------------------
# Ground truth


@dataclass(frozen=True)
class FeatureTruth:
    """Where a mark's feature is in the image.

    Attributes
    ----------
    target : str
        Target name.
    box : (x0, y0, x1, y1)
        Bounding box of the projected feature region's corners, pixels.
    center : (u, v)
        Projection of the region's centre, pixels.
    point : (u, v)
        Projection of the mark's point that the target reports as a detection's ``center``
        (:attr:`Feature.point`; the mark's centre but for the blackboard's corner), pixels.
    """

    target: str
    box: tuple[float, float, float, float]
    center: tuple[float, float]
    point: tuple[float, float]


@dataclass(frozen=True)
class MarkTruth:
    """Ground truth of one mark in view.

    Attributes
    ----------
    id, mark : str
        The instance's id and model name.
    corners : tuple of four (u, v)
        Projected outline, pixels: top-left, top-right, bottom-right, bottom-left of the
        mark's face.
    box : (x0, y0, x1, y1)
        Bounding box of the corners, clipped to the image, pixels.
    center : (u, v)
        Projection of the mark's centre, pixels (may lie outside the image).
    distance : float
        Camera to mark centre, metres.
    depth : float
        Mark centre along the optical axis, metres.
    bearing : float
        Direction to the mark centre in the vehicle frame, radians, positive to the left.
    features : tuple of FeatureTruth
        The features whose roll matches the mark's (±20°) and whose region is wholly in the image.
    """

    id: str
    mark: str
    corners: tuple[tuple[float, float], ...]
    box: tuple[float, float, float, float]
    center: tuple[float, float]
    distance: float
    depth: float
    bearing: float
    features: tuple[FeatureTruth, ...]

    @property
    def targets(self) -> tuple[str, ...]:
        """Names of the targets in view."""
        return tuple(f.target for f in self.features)


@dataclass(frozen=True, eq=False)
class Frame:
    """A rendered frame.

    Attributes
    ----------
    image : ndarray, shape (H, W)
        Readings, uint8 (``bits=8``) or uint16 0..1023 (``bits=10``).
    truth : list of MarkTruth
        The marks in view, in the scene's order.
    view : Viewpoint
        Where it was taken from.
    bits : int
        8 or 10.
    """

    image: np.ndarray
    truth: list[MarkTruth]
    view: Viewpoint
    bits: int = 8

    def find(self, target: str) -> list[FeatureTruth]:
        """Every feature of ``target`` in view."""
        return [f for t in self.truth for f in t.features if f.target == target]


# ---------------------------------------------------------------------------------------------
# Checks and geometry


def _check_vec3(value, name: str) -> None:
    try:
        ok = len(value) == 3
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"The parameter `{name}` must be three numbers (x, y, z), got {value!r}")
    for v in value:
        check_number(v, name)


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _map_position(m: MarkInstance, feature: Feature) -> tuple[float, float, float, float]:
    """x, y, height (metres) of the point of a mark that its target reports (the feature's
    :attr:`Feature.point`) and its facing (radians)."""
    x, y, z = np.asarray(m.centre, float)
    if feature.point != (0.0, 0.0):
        a, b = face_axes(m.facing, m.roll)
        x, y, z = np.asarray(m.centre, float) + feature.point[0] * a + feature.point[1] * b
    return float(x), float(y), float(z), math.radians(m.facing)
