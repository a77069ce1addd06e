"""A drive along an aisle whose wall carries one mark repeated: the plant as it really is.

The wall runs east along y = :data:`WALL_Y` and faces south; the marks (thesis Fig. 6.2's 2 x 2
gray-square card by default) hang on it every ``spacing`` metres, ids ``Q0``, ``Q1``, ... from
x = 0. The vehicle drives east along the aisle ``standoff`` metres from the wall with its
camera panned 90° to the left, square on to the wall, and may reverse back: two or three marks
are in view at a time, and each looks exactly like its neighbours.

What tells the marks apart, if anything, is chosen per scene:

- ``heights="equal"``: every mark at the same height; a shift of the pose by one spacing is
  then unobservable while the row's ends are out of view.
- ``heights="coded"``: the heights follow a De Bruijn sequence over four levels
  (:data:`HEIGHT_LEVELS`), so that any two neighbours' heights occur once along the row.
- ``gap_after=k``: after mark ``k`` the wall is bare long enough that the camera sees no mark
  over ``gap`` metres of driving.
- ``distractor=k``: a card of another target (``wang-two-bar``) hangs beside mark ``k`` and is
  not on the map, while a mapped one (``W1``) hangs before the row's start: a false find of a
  mapped target beside a mark.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_int, check_number
from ..pose import Camera
from .drive import Drive, drive_along
from .scene import Clutter, MarkInstance, Scene, Wall

WALL_Y = 4.0
"""The wall's plane, metres: y = 4 in the world frame, facing -y."""

HEIGHT_LEVELS = (-0.12, -0.04, 0.04, 0.12)
"""Height offsets of the coded row, metres, about ``height``."""

_DE_BRUIJN_4_2 = (0, 0, 1, 0, 2, 0, 3, 1, 1, 2, 1, 3, 2, 2, 3, 3, 0)
"""Four symbols whose 16 ordered pairs each occur once among consecutive entries."""

DISTRACTOR_OFFSET = 0.22
"""How far right of its mark (as the camera sees it) the distractor card hangs, metres."""


def aisle_scene(
    count: int = 14,
    spacing: float = 0.7,
    *,
    heights: str = "equal",
    height: float = 1.1,
    gap_after: int | None = None,
    gap: float = 1.0,
    standoff: float = 3.0,
    distractor: int | None = None,
    mark: str = "gray-squares",
) -> Scene:
    """The aisle's wall with ``count`` identical marks.

    Parameters
    ----------
    count : int
        Marks in the row, 2..200.
    spacing : float
        Metres between neighbours' centres.
    heights : {"equal", "coded"}
        Every mark at ``height``, or at ``height`` plus :data:`HEIGHT_LEVELS` in a De Bruijn
        order (repeating after 17 marks).
    height : float
        Metres above the floor of the marks' centres.
    gap_after : int, optional
        Index of the mark after which the wall is bare: the next mark is moved on so that a
        camera ``standoff`` metres away, turned by up to 4° from square, sees none over ``gap``
        metres of driving.
    gap : float
        That stretch, metres.
    standoff : float
        The vehicle's distance from the wall the gap is sized for, metres.
    distractor : int, optional
        Index of the mark beside which an unmapped ``wang-two-bar`` card hangs (id ``X1``);
        with it, a mapped card ``W1`` hangs 1.2 m before the row's first mark.
    mark : str
        The mark model repeated (a key of :data:`vislandmark.synth.marks.MARKS`).

    Returns
    -------
    Scene
        Named ``"aisle"``; ids ``Q0``... in the row's order.
    """
    count = check_int(count, "count", low=2, high=200)
    spacing = check_number(spacing, "spacing", low=0.2, high=10.0)
    check_choice(heights, "heights", ("equal", "coded"))
    height = check_number(height, "height", low=0.2, high=2.8)
    gap = check_number(gap, "gap", low=0.0, high=20.0)
    standoff = check_number(standoff, "standoff", low=0.5, high=20.0)
    if gap_after is not None:
        gap_after = check_int(gap_after, "gap_after", low=0, high=count - 2)
    if distractor is not None:
        distractor = check_int(distractor, "distractor", low=0, high=count - 1)
    xs = spacing * np.arange(count, dtype=float)
    if gap_after is not None:
        hfov = Camera.thesis().fov[0]
        sway = 2 * standoff * math.tan(math.radians(4.0))
        bare = 2 * standoff * math.tan(hfov / 2) + sway + 0.2 + gap
        xs[gap_after + 1 :] += max(bare - spacing, 0.0)
    code = [HEIGHT_LEVELS[_DE_BRUIJN_4_2[k % len(_DE_BRUIJN_4_2)]] for k in range(count)]
    offsets = code if heights == "coded" else [0.0] * count
    marks = [
        MarkInstance(mark, (float(x), WALL_Y, height + dz), 270.0, 0.0, f"Q{k}")
        for k, (x, dz) in enumerate(zip(xs, offsets))
    ]
    if distractor is not None:
        x = float(xs[distractor]) + DISTRACTOR_OFFSET
        marks.append(MarkInstance("wang-two-bar", (x, WALL_Y, height), 270.0, 0.0, "X1"))
        marks.append(MarkInstance("wang-two-bar", (-1.2, WALL_Y, height), 270.0, 0.0, "W1"))
    length = float(xs[-1]) + 12.0
    centre_x = float(xs[-1]) / 2
    walls = (
        Wall((centre_x, WALL_Y, 1.5), 270.0, length, 3.0, 0.30, texture=0.03, seed=7),
        Wall((centre_x, WALL_Y - 9.0, 1.5), 90.0, length, 3.0, 0.35, seed=8),
    )
    clutter = (
        Clutter("line", (centre_x, WALL_Y, 0.06), 270.0, length, 0.12, 0.12),
        Clutter("line", (centre_x, WALL_Y, 2.2), 270.0, length, 0.03, 0.6),
        Clutter("door", (float(xs[-1]) + 2.5, WALL_Y, 1.0), 270.0, 0.92, 2.0, 0.45),
        Clutter("poster", (-2.6, WALL_Y, 1.4), 270.0, 0.5, 0.7, 0.5, seed=12),
    )
    return Scene(walls, tuple(marks), clutter, name="aisle")


@dataclass(frozen=True)
class AislePath:
    """The vehicle's path along the aisle, as a function of time.

    Forward (east, heading about 0) from ``start`` to ``end`` with a smooth start and stop over
    ``forward_s`` seconds; then, with ``reverse_s`` > 0, back in reverse to ``back`` over that
    time, the heading still east. A gentle sideways sway of ``sway`` metres bends the path, so
    the heading wanders by a few degrees.

    Parameters
    ----------
    start, end, back : float
        x positions, metres.
    forward_s, reverse_s : float
        Durations of the legs, seconds.
    standoff : float
        Distance from the wall, metres.
    sway : float
        Sideways amplitude, metres.
    """

    start: float = -0.5
    end: float = 6.0
    back: float = 3.0
    forward_s: float = 14.0
    reverse_s: float = 0.0
    standoff: float = 3.0
    sway: float = 0.05

    def __call__(self, t):
        """(xy (N, 2) metres, heading (N,) radians, forward (N,) bool) at times ``t``, seconds."""
        t = np.asarray(t, dtype=float)
        fwd = t < self.forward_s
        tau_f = np.clip(t / self.forward_s, 0.0, 1.0)
        tau_r = np.clip((t - self.forward_s) / max(self.reverse_s, 1e-9), 0.0, 1.0)
        s_f = (1 - np.cos(np.pi * tau_f)) / 2
        s_r = (1 - np.cos(np.pi * tau_r)) / 2 if self.reverse_s > 0 else np.zeros_like(t)
        x = self.start + (self.end - self.start) * s_f - (self.end - self.back) * s_r
        dx_dt = np.where(
            fwd,
            (self.end - self.start) * np.pi / (2 * self.forward_s) * np.sin(np.pi * tau_f),
            -(self.end - self.back)
            * np.pi
            / (2 * max(self.reverse_s, 1e-9))
            * np.sin(np.pi * tau_r),
        )
        wave = 2 * np.pi / 3.0
        y = WALL_Y - self.standoff + self.sway * np.sin(wave * x)
        slope = self.sway * wave * np.cos(wave * x)
        heading = np.arctan(slope)
        return np.column_stack([x, y]), heading, fwd | (dx_dt >= 0)


def aisle_drive(
    scene: Scene | None = None,
    path: AislePath | None = None,
    *,
    fps: float = 10.0,
    camera_height: float = 1.0,
    unmapped: tuple[str, ...] | None = None,
    **odometry_errors,
) -> Drive:
    """A drive along :func:`aisle_scene`'s wall with the camera panned 90° to the left.

    Parameters
    ----------
    scene : Scene, optional
        Default ``aisle_scene()``: 14 marks at equal heights.
    path : AislePath, optional
        Default ``AislePath()``: 6.5 m east in 14 s.
    fps : float, keyword only
        Frames per second.
    camera_height : float, keyword only
        The camera's optical centre above the floor, metres.
    unmapped : tuple of str, keyword only
        Ids left off the map; default the distractor ``X1`` when there is one.
    **odometry_errors
        ``scale_error``, ``heading_drift``, ``slip``, ``turn_noise``, ``drift_noise``,
        ``odom_rate``, ``noise``, ``seed`` of :func:`~vislandmark.synth.drive.drive_along`.

    Returns
    -------
    Drive
    """
    scene = aisle_scene() if scene is None else scene
    path = AislePath() if path is None else path
    if unmapped is None:
        unmapped = tuple(m.id for m in scene.marks if m.id == "X1")
    camera = dataclasses.replace(
        Camera.thesis(pan=math.pi / 2), mount_height=check_number(camera_height, "camera_height")
    )
    return drive_along(
        scene,
        path,
        path.forward_s + path.reverse_s,
        fps,
        camera=camera,
        unmapped=unmapped,
        path_params=dataclasses.asdict(path),
        **odometry_errors,
    )
