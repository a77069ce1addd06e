"""The simulated camera and scenes: frames with ground truth for the tests, benchmarks and demo.

A :class:`Scene` holds planar surfaces in a room — walls, clutter that is not a mark, and guide
marks (:data:`MARKS`) — in the world frame (x, y on the floor, z up, metres; ROS REP 103). A
:class:`Viewpoint` places the camera by the vehicle's pose. :func:`render` draws every surface's
reflectance map box-filtered over one pixel's footprint (exactly, from its rectangles), warps it
into the image by its plane-to-image homography (``cv2.warpPerspective``, linear, two texels a
pixel) and composites the surfaces back to front. The light then gives object brightness

    O = EXPOSURE · reflectance · illumination        (EXPOSURE = 280, so white 0.85 gives 238)

and the sensor turns it into readings as the thesis's camera did: the response of Table 4.1
(:func:`response`), the analogue bandwidth blur (edges over 5 pixels along rows and 3 down columns,
§6.5.2), Gaussian noise, saturation and 8-bit (or 10-bit, §7.1.1) quantisation.

Examples
--------
>>> frame = render_lab("switch-3.9m", seed=1)
>>> frame.image.shape, frame.image.dtype.name, [t.mark for t in frame.truth]
((480, 512), 'uint8', ['switch-plate'])
>>> [f.target for f in frame.truth[0].features]
['switch-plate']
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .._validate import check_choice, check_int, check_number
from ..pose.camera import Camera
from . import render as R
from .marks import CLUTTER_KINDS, MARKS, Feature, MarkModel, Patch, mark_texture
from .render import NEAR
from .response import EXPOSURE, RESPONSE_TABLE, inverse_response, response

__all__ = [
    "EXPOSURE",
    "MARKS",
    "RESPONSE_TABLE",
    "Clutter",
    "Feature",
    "FeatureTruth",
    "Frame",
    "Light",
    "MappedMark",
    "MarkInstance",
    "MarkModel",
    "MarkTruth",
    "Patch",
    "Placement",
    "Scene",
    "Viewpoint",
    "Wall",
    "inverse_response",
    "lab_scene",
    "mark_texture",
    "render",
    "render_lab",
    "render_mark",
    "response",
    "scene_names",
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
        What is drawn on it (see the module ``_synth_marks.clutter_patches``).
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
class MappedMark:
    """A mark as a localisation map knows it.

    Attributes
    ----------
    id : str
        Identifier.
    target : str
        Name of the target that recognises it at its roll ("" when none does).
    x, y, height : float
        Position of its centre, metres (world frame).
    facing : float
        Direction its face points to, radians counter-clockwise from +x.
    """

    id: str
    target: str
    x: float
    y: float
    height: float
    facing: float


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

    def map_marks(self) -> list[MappedMark]:
        """The marks as a localisation map: id, target, x, y, height, facing (radians)."""
        out = []
        for m in self.marks:
            feats = m.features()
            out.append(
                MappedMark(
                    m.id,
                    feats[0].target if feats else "",
                    float(m.centre[0]),
                    float(m.centre[1]),
                    float(m.centre[2]),
                    math.radians(m.facing),
                )
            )
        return out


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
        cam = Camera.thesis() if self.camera is None else self.camera
        if not isinstance(cam, Camera):
            raise TypeError(f"The parameter `camera` must be a Camera, got {type(cam).__name__}")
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
# Results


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
    """

    target: str
    box: tuple[float, float, float, float]
    center: tuple[float, float]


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
# Rendering


def render(
    scene: Scene,
    view: Viewpoint,
    *,
    illumination: float = 1.0,
    light: Light | None = None,
    noise: float = 1.0,
    bits: int = 8,
    seed: int = 0,
) -> Frame:
    """Render the camera's frame of a scene, with the ground truth of every mark in view.

    Parameters
    ----------
    scene : Scene
    view : Viewpoint
    illumination : float
        Global illumination level, ×1 nominal (0.35: thesis App. D.1; 1.4: App. D.3), 0.01..20.
    light : Light or None
        A directional light from one side (rims and shadows of raised marks), or none.
    noise : float
        Standard deviation of the sensor noise, reading levels (8-bit or 10-bit units), 0..50.
    bits : {8, 10}
        Grabber depth: uint8 0..255, or uint16 0..1023 with the response scaled ×1023/255.
    seed : int
        Seed of the noise (numpy Generator); the scene itself does not change with it.

    Returns
    -------
    Frame

    Notes
    -----
    1. Each visible surface is clipped to the view frustum; its reflectance map and coverage are
       drawn on a texel grid of two texels per pixel footprint (one for walls and the floor),
       each texel the exact mean over a pixel-sized box; multiplied by the wall's texture and
       illumination gradient; and warped (premultiplied, linear) by the homography
       K·[R·a, R·b, R·(c − C)] from the face to the image.
    2. Surfaces are composited in painter's order: farthest first; what hangs on a wall is drawn
       just after it (clutter, then shadows, then marks).
    3. O = EXPOSURE · illumination · (composite); with lens distortion the composite is remapped.
    4. Reading = response(O); blurred by a Gaussian of sigma 1.0 px along rows (5 taps) and
       0.6 px down columns (3 taps); noise added; clipped to 0..255 (or 1023) and rounded.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"The parameter `scene` must be a Scene, got {type(scene).__name__}")
    if not isinstance(view, Viewpoint):
        raise TypeError(f"The parameter `view` must be a Viewpoint, got {type(view).__name__}")
    illumination = check_number(illumination, "illumination", low=0.01, high=20.0)
    if light is not None and not isinstance(light, Light):
        raise TypeError(f"The parameter `light` must be a Light or None, got {light!r}")
    noise = check_number(noise, "noise", low=0.0, high=50.0)
    check_choice(bits, "bits", (8, 10))
    seed = check_int(seed, "seed", low=0)

    cam = view.camera
    rot, origin = R.camera_pose(view)
    canvas = R.Canvas.of(cam)
    radiance = np.full((canvas.height, canvas.width), scene.background, np.float32)
    for surf in R.in_painter_order(R.surfaces(scene, light), rot, origin, canvas):
        R.draw(radiance, surf, rot, origin, canvas)
    radiance *= np.float32(EXPOSURE * illumination)
    if canvas.map_x is not None:
        radiance = cv2.remap(
            radiance, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
    image = R.sensor(radiance, noise=noise, bits=bits, seed=seed)
    truth = [t for m in scene.marks if (t := _truth(m, rot, origin, cam, view)) is not None]
    return Frame(image, truth, view, bits)


def render_mark(
    mark: str,
    distance: float,
    *,
    pan: float = 0.0,
    tilt: float = 0.0,
    slant: float = 0.0,
    roll: float = 0.0,
    illumination: float = 1.0,
    noise: float = 1.0,
    bits: int = 8,
    seed: int = 0,
    wall: float | None = None,
    light: Light | None = None,
    camera: Camera | None = None,
) -> Frame:
    """One mark on a plain wall straight ahead of the camera, for tests.

    The camera stands at the origin 1.0 m above the floor looking along +x; the mark's centre is
    at (distance, 0, 1.0) on a wall 20 m wide and 6 m tall facing the camera, turned by ``slant``
    about the vertical through the mark.

    Parameters
    ----------
    mark : str
        A key of :data:`MARKS`.
    distance : float
        Camera to mark centre, metres, 0.2..100.
    pan, tilt : float
        Camera mount angles, degrees (pan left positive, tilt up positive).
    slant : float
        Wall (and mark) turned about the vertical axis, degrees counter-clockwise seen from above,
        −80..80.
    roll : float
        The mark's in-plane rotation, degrees, counter-clockwise as seen facing it.
    illumination, noise, bits, seed, light
        As :func:`render`.
    wall : float, optional
        Wall reflectance; by default the mark model's usual wall (0.22, a mid-gray factory wall;
        0.80 for the blackboard).
    camera : Camera or None
        Intrinsics; None is the thesis camera.

    Returns
    -------
    Frame
    """
    check_choice(mark, "mark", tuple(MARKS))
    distance = check_number(distance, "distance", low=0.2, high=100.0)
    slant = check_number(slant, "slant", low=-80.0, high=80.0)
    pan = check_number(pan, "pan", low=-180.0, high=180.0)
    tilt = check_number(tilt, "tilt", low=-90.0, high=90.0)
    wall = MARKS[mark].wall if wall is None else check_number(wall, "wall", low=0.0, high=1.5)
    facing = 180.0 + slant
    scene = Scene(
        walls=(Wall((distance, 0.0, 1.0), facing, 20.0, 6.0, wall),),
        marks=(MarkInstance(mark, (distance, 0.0, 1.0), facing, roll),),
        floor=None,
        name=f"{mark} at {distance:g} m",
    )
    view = Viewpoint(0.0, 0.0, 0.0, 1.0, math.radians(pan), math.radians(tilt), camera)
    return render(
        scene, view, illumination=illumination, light=light, noise=noise, bits=bits, seed=seed
    )


def scene_names() -> tuple[str, ...]:
    """Names of the lab scenes reproducing thesis chapter 6 (and the demo scene ``"lab"``)."""
    from .lab import SCENES

    return tuple(SCENES)


def lab_scene(name: str) -> tuple[Scene, Viewpoint, dict]:
    """A named scene of thesis chapter 6: the scene, the viewpoint and the keyword arguments of
    :func:`render` (illumination, light) that reproduce it. See :func:`scene_names`."""
    from .lab import SCENES

    check_choice(name, "name", tuple(SCENES))
    scene, view, kwargs = SCENES[name]()
    return scene, view, dict(kwargs)


def render_lab(name: str, seed: int = 0, **kwargs) -> Frame:
    """Render the named lab scene; ``kwargs`` override its render arguments (e.g. ``noise``)."""
    scene, view, defaults = lab_scene(name)
    defaults.update(kwargs)
    return render(scene, view, seed=seed, **defaults)


# ---------------------------------------------------------------------------------------------
# Geometry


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


def _truth(
    m: MarkInstance, rot: np.ndarray, origin: np.ndarray, cam: Camera, view: Viewpoint
) -> MarkTruth | None:
    model = m.model
    a, b = R.face_axes(m.facing, m.roll)
    centre = np.array(m.centre, float)
    if np.dot(np.cross(b, a), origin - centre) <= 0:
        return None
    w, h = model.width / 2, model.height / 2

    def to_cam(face: np.ndarray) -> np.ndarray:
        return (centre + face[:, :1] * a + face[:, 1:] * b - origin) @ rot.T

    pts = to_cam(np.array([[-w, -h], [w, -h], [w, h], [-w, h], [0.0, 0.0]]))
    if (pts[:, 2] < NEAR).any():
        return None
    uv = R.project(pts, cam)
    corners = uv[:4]
    lo = corners.min(axis=0)
    hi = corners.max(axis=0)
    if hi[0] < 0 or hi[1] < 0 or lo[0] > cam.width - 1 or lo[1] > cam.height - 1:
        return None
    box = (
        max(0.0, lo[0]),
        max(0.0, lo[1]),
        min(cam.width - 1.0, hi[0]),
        min(cam.height - 1.0, hi[1]),
    )
    features = []
    for f in m.features():
        fx0, fy0, fx1, fy1 = f.region
        fp = to_cam(
            np.array(
                [[fx0, fy0], [fx1, fy0], [fx1, fy1], [fx0, fy1], [(fx0 + fx1) / 2, (fy0 + fy1) / 2]]
            )
        )
        fuv = R.project(fp, cam)
        c = fuv[:4]
        if (c < 0).any() or (c[:, 0] > cam.width - 1).any() or (c[:, 1] > cam.height - 1).any():
            continue
        fb = c.min(axis=0)
        ft = c.max(axis=0)
        features.append(
            FeatureTruth(
                f.target,
                (float(fb[0]), float(fb[1]), float(ft[0]), float(ft[1])),
                (float(fuv[4, 0]), float(fuv[4, 1])),
            )
        )
    rel = centre - origin
    local = rel[:2] @ np.array(
        [
            [math.cos(view.heading), -math.sin(view.heading)],
            [math.sin(view.heading), math.cos(view.heading)],
        ]
    )
    return MarkTruth(
        id=m.id,
        mark=m.mark,
        corners=tuple((float(cu), float(cv)) for cu, cv in corners),
        box=tuple(float(v) for v in box),
        center=(float(uv[4, 0]), float(uv[4, 1])),
        distance=float(np.linalg.norm(rel)),
        depth=float(pts[4, 2]),
        bearing=float(math.atan2(local[1], local[0])),
        features=tuple(features),
    )
