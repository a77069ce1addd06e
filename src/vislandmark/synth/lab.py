"""The named scenes: thesis chapter 6 and the demo room (:func:`lab_scene`, :func:`render_lab`).

Single-wall scenes put the camera at the origin looking along +x at a wall x = D facing it; on
that wall a point ``r`` metres to the right (as the camera sees it) is y = −r.

The outlet and the switch plate hang on a darker wall (0.22), as the built-in target files for
them assume; the gray patterns and the machine on the default mid-gray (0.30).
"""

from __future__ import annotations

import math

from .._validate import check_choice
from .render import render
from .scene import Clutter, Frame, Light, MarkInstance, Scene, Viewpoint, Wall

__all__ = ["lab_scene", "render_lab", "scene_names"]

DARK_WALL = 0.22
"""Reflectance of the wall carrying the outlet and the switch plate."""


def _front(d: float, right: float, z: float) -> tuple[float, float, float]:
    """A point on the wall x = d, ``right`` metres right of the optical axis, at height z."""
    return (d, -right, z)


def _front_wall(d: float, reflectance: float = 0.30, **kwargs) -> Wall:
    return Wall((d, 0.0, 1.5), 180.0, 12.0, 3.0, reflectance, **kwargs)


def _side_walls(d: float) -> tuple[Wall, ...]:
    return (
        Wall((d / 2, -6.0, 1.5), 90.0, d, 3.0, 0.35, seed=1),
        Wall((d / 2, 6.0, 1.5), 270.0, d, 3.0, 0.35, seed=2),
    )


def _gray_pair(d: float) -> tuple[Scene, Viewpoint, dict]:
    """Fig. 6.2: two gray-square patterns, the right-top one turned 90° clockwise, at 5.5 m."""
    marks = (
        MarkInstance("gray-squares", _front(d, -0.25, 0.86), 180.0, 0.0, "gray-left"),
        MarkInstance("gray-squares", _front(d, 0.28, 1.14), 180.0, -90.0, "gray-right"),
    )
    clutter = (
        Clutter("door", _front(d, -1.35, 1.0), 180.0, 0.92, 2.0, 0.45),
        Clutter("poster", _front(d, 0.95, 1.45), 180.0, 0.45, 0.6, 0.5, seed=3),
        Clutter("line", _front(d, 0.0, 2.05), 180.0, 6.0, 0.03, 0.6),
        Clutter("line", _front(d, 0.0, 0.06), 180.0, 12.0, 0.12, 0.12),
    )
    scene = Scene((_front_wall(d), *_side_walls(d)), marks, clutter, name="fig6.2")
    return scene, Viewpoint(0.0, 0.0, 0.0, 1.0), {}


def _gray_near(side: bool) -> tuple[Scene, Viewpoint, dict]:
    """Fig. 6.3: the left-bottom pattern of Fig. 6.2 at 1 m, front-on or from ~30° to its left."""
    d = 1.0
    marks = (MarkInstance("gray-squares", _front(d, 0.0, 1.0), 180.0, 0.0, "gray-left"),)
    clutter = (Clutter("line", _front(d, 0.24, 1.0), 180.0, 0.02, 2.0, 0.15),)
    scene = Scene((_front_wall(d), *_side_walls(d)), marks, clutter, name="fig6.3")
    if not side:
        return scene, Viewpoint(0.0, 0.0, 0.0, 1.0), {}
    off = math.radians(30.0)
    # the camera's left as it faces the wall is +y
    x, y = d - d * math.cos(off), d * math.sin(off)
    scene = Scene(scene.walls, marks, clutter, name="fig6.3-side")
    return scene, Viewpoint(x, y, math.atan2(-y, d - x), 1.0), {}


def _outlet(d: float, illumination: float) -> tuple[Scene, Viewpoint, dict]:
    """Fig. 6.4, D.2, D.3: a duplex outlet low on the wall."""
    marks = (MarkInstance("outlet", _front(d, 0.05, 0.42), 180.0, 0.0, "outlet"),)
    clutter = (
        Clutter("line", _front(d, 0.0, 0.06), 180.0, 12.0, 0.12, 0.12),
        Clutter("poster", _front(d, -0.65, 1.05), 180.0, 0.5, 0.7, 0.45, seed=5),
        Clutter("line", _front(d, 0.55, 0.8), 180.0, 0.025, 1.6, 0.6),
        Clutter("box", (d - 0.45, 0.95, 0.3), 180.0, 0.6, 0.6, 0.42),
    )
    walls = (_front_wall(d, DARK_WALL), *_side_walls(d))
    scene = Scene(walls, marks, clutter, name=f"outlet-{d:g}m")
    kwargs = {} if illumination == 1.0 else {"illumination": illumination}
    return scene, Viewpoint(0.0, 0.0, 0.0, 0.7), kwargs


def _switch(d: float, side: str | None) -> tuple[Scene, Viewpoint, dict]:
    """Fig. 6.6, D.4: a toggle switch plate at 1.2 m, optionally lit from one side."""
    marks = (MarkInstance("switch-plate", _front(d, 0.0, 1.2), 180.0, 0.0, "switch"),)
    clutter = (
        Clutter("door", _front(d, 0.75, 1.0), 180.0, 0.92, 2.0, 0.5),
        Clutter("line", _front(d, -0.08, 1.6), 180.0, 0.02, 1.2, 0.65),
        Clutter("poster", _front(d, -0.8, 1.35), 180.0, 0.4, 0.5, 0.6, seed=8),
    )
    walls = (_front_wall(d, DARK_WALL), *_side_walls(d))
    scene = Scene(walls, marks, clutter, name=f"switch-{d:g}m")
    kwargs = {} if side is None else {"light": Light(side, 0.9)}
    return scene, Viewpoint(0.0, 0.0, 0.0, 1.0), kwargs


def _machine(d: float) -> tuple[Scene, Viewpoint, dict]:
    """Fig. 6.8: a label on a dark panel on the back of a machine standing before a wall."""
    marks = (MarkInstance("machine-label", (d, 0.05, 1.0), 180.0, 0.0, "machine"),)
    clutter = (
        Clutter("panel", (d, 0.0, 0.75), 180.0, 1.1, 1.5, 0.40),
        Clutter("line", (d, 0.0, 1.3), 180.0, 1.1, 0.02, 0.2),
        Clutter("poster", _front(d + 1.5, -1.0, 1.4), 180.0, 0.5, 0.7, 0.5, seed=11),
    )
    walls = (_front_wall(d + 1.5), *_side_walls(d + 1.5))
    return Scene(walls, marks, clutter, name=f"machine-{d:g}m"), Viewpoint(0, 0, 0, 1.0), {}


def _blackboard() -> tuple[Scene, Viewpoint, dict]:
    """Fig. 6.7: a wood-framed blackboard on a white wall, seen at 3 m tilted up 7°."""
    d = 3.0
    marks = (MarkInstance("blackboard", _front(d, 0.3, 1.45), 180.0, 0.0, "blackboard"),)
    clutter = (
        Clutter("line", _front(d, 0.0, 0.06), 180.0, 12.0, 0.12, 0.15),
        Clutter("poster", _front(d, -0.75, 1.3), 180.0, 0.3, 0.42, 0.55, seed=4),
    )
    scene = Scene((_front_wall(d, 0.80), *_side_walls(d)), marks, clutter, name="blackboard")
    return scene, Viewpoint(0.0, 0.0, 0.0, 1.0, tilt=math.radians(7.0)), {}


def _clutter() -> tuple[Scene, Viewpoint, dict]:
    """Walls and clutter only: a room corner with a door, a window, posters, lines and a box."""
    scene, view, _ = _room(with_marks=False)
    return scene, view, {}


ROOM = (8.0, 6.0)
"""The demo room: x from 0 to 8 m, y from 0 to 6 m, 3 m high."""

LAB_POSE = (5.2, 3.6, 41.0)
"""The demo vehicle's pose: x, y (metres) and heading (degrees), facing the room's NE corner."""

LAB_MARKS = (
    ("wang-two-bar", "W1", -13.0, 1.1),
    ("switch-plate", "S1", -8.0, 1.2),
    ("outlet", "O1", -4.0, 0.45),
    ("gray-squares", "G1", 5.0, 1.1),
    ("machine-label", "M1", 11.5, 0.8),
)
"""The demo marks: model, id, bearing from the vehicle (degrees, left positive), height (m)."""


def _on_room_wall(x: float, y: float, angle: float) -> tuple[tuple[float, float, float], float]:
    """Where the ray from (x, y) at ``angle`` (degrees) meets the wall x = 8 or y = 6, and that
    wall's facing."""
    lx, ly = ROOM
    t = math.radians(angle)
    hit_y = y + (lx - x) * math.tan(t)
    if hit_y <= ly:
        return (lx, hit_y, 0.0), 180.0
    return (x + (ly - y) / math.tan(t), ly, 0.0), 270.0


def _room(with_marks: bool = True) -> tuple[Scene, Viewpoint, dict]:
    """The demo: a room corner seen from 3-4 m with five marks on two walls, among clutter."""
    lx, ly = ROOM
    walls = (
        Wall.between((0.0, 0.0), (lx, 0.0), reflectance=0.35, seed=11),
        Wall.between((lx, 0.0), (lx, ly), reflectance=DARK_WALL, gradient=0.04, seed=12),
        Wall.between((lx, ly), (0.0, ly), reflectance=DARK_WALL, gradient=-0.03, seed=13),
        Wall.between((0.0, ly), (0.0, 0.0), reflectance=0.35, seed=14),
    )
    x, y, heading = LAB_POSE
    marks = []
    for model, ident, bearing, z in LAB_MARKS:
        (mx, my, _), facing = _on_room_wall(x, y, heading + bearing)
        marks.append(MarkInstance(model, (mx, my, z), facing, 0.0, ident))
    east, north = 180.0, 270.0  # facings of the walls x = 8 and y = 6
    clutter = (
        Clutter("line", (lx, 3.0, 0.06), east, 6.0, 0.12, 0.12),
        Clutter("line", (4.0, ly, 0.06), north, 8.0, 0.12, 0.12),
        Clutter("line", (lx, 3.0, 1.6), east, 6.0, 0.03, 0.65),
        Clutter("line", (4.0, ly, 1.6), north, 8.0, 0.03, 0.65),
        Clutter("door", (lx, 4.2, 1.0), east, 0.92, 2.0, 0.5),
        Clutter("poster", (lx, 5.45, 1.7), east, 0.4, 0.5, 0.5, seed=21),
        Clutter("window", (6.9, ly, 1.75), north, 0.9, 0.6, 0.6),
        Clutter("line", (7.85, ly, 1.2), north, 0.03, 2.4, 0.2),
        Clutter("box", (6.3, 5.5, 0.3), 255.0, 0.7, 0.6, 0.42),
        Clutter("box", (7.55, 5.0, 0.25), 200.0, 0.5, 0.5, 0.38),
    )
    scene = Scene(
        walls,
        tuple(marks) if with_marks else (),
        clutter,
        name="lab" if with_marks else "clutter",
    )
    return scene, Viewpoint(x, y, math.radians(heading), 1.0), {}


SCENES = {
    "fig6.2": lambda: _gray_pair(5.5),
    "appD.1": lambda: (*_gray_pair(5.5)[:2], {"illumination": 0.35}),
    "fig6.3": lambda: _gray_near(False),
    "fig6.3-side": lambda: _gray_near(True),
    "outlet-3.5m": lambda: _outlet(3.5, 1.0),
    "outlet-5.3m": lambda: _outlet(5.3, 1.0),
    "outlet-3.5m-bright": lambda: _outlet(3.5, 1.4),
    "switch-3.9m": lambda: _switch(3.9, None),
    "switch-2.3m": lambda: _switch(2.3, None),
    "switch-3.9m-light-left": lambda: _switch(3.9, "left"),
    "switch-3.9m-light-right": lambda: _switch(3.9, "right"),
    "machine-1.5m": lambda: _machine(1.5),
    "machine-3.6m": lambda: _machine(3.6),
    "blackboard": _blackboard,
    "clutter": _clutter,
    "lab": _room,
}
"""Scene builders by name; each returns (Scene, Viewpoint, render keyword arguments)."""

EXPECTED = {
    "fig6.2": ("gray-squares-a", "gray-squares-b", "gray-squares-c"),
    "appD.1": ("gray-squares-a", "gray-squares-b", "gray-squares-c"),
    "fig6.3": ("gray-squares-a", "gray-squares-b"),
    "fig6.3-side": ("gray-squares-a", "gray-squares-b"),
    "outlet-3.5m": ("outlet",),
    "outlet-5.3m": ("outlet",),
    "outlet-3.5m-bright": ("outlet",),
    "switch-3.9m": ("switch-plate",),
    "switch-2.3m": ("switch-plate",),
    "switch-3.9m-light-left": ("switch-plate",),
    "switch-3.9m-light-right": ("switch-plate",),
    "machine-1.5m": ("machine-label",),
    "machine-3.6m": ("machine-label",),
    "blackboard": ("blackboard-corner",),
    "clutter": (),
    "lab": (
        "gray-squares-a",
        "gray-squares-b",
        "outlet",
        "wang-two-bar",
        "switch-plate",
        "machine-label",
    ),
}
"""The targets whose features are in view in each scene."""


def scene_names() -> tuple[str, ...]:
    """Names of the lab scenes reproducing thesis chapter 6 (and the demo scene ``"lab"``)."""
    return tuple(SCENES)


def lab_scene(name: str) -> tuple[Scene, Viewpoint, dict]:
    """A named scene of thesis chapter 6: the scene, the viewpoint and the keyword arguments of
    :func:`render` (illumination, light) that reproduce it. See :func:`scene_names`."""
    check_choice(name, "name", tuple(SCENES))
    scene, view, kwargs = SCENES[name]()
    return scene, view, dict(kwargs)


def render_lab(name: str, seed: int = 0, **kwargs) -> Frame:
    """Render the named lab scene; ``kwargs`` override its render arguments (e.g. ``noise``)."""
    scene, view, defaults = lab_scene(name)
    defaults.update(kwargs)
    return render(scene, view, seed=seed, **defaults)
