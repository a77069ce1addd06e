"""Mirror and roll symmetry of recognition.

Mirroring a frame left-right reverses every row's scan over the mark: an edge met dark to bright
(rising) becomes bright to dark (falling), and an edge on the right of the primary one lies on
its left. The mirrored target therefore has every horizontal edge's ``direction`` and ``side``
swapped (its distances, ratios, contrasts and levels unchanged); the columns are unchanged, so
its vertical identifiers are the same; its anchor (fx, fy) becomes (1 − fx, fy). On the
mirrored frame it gives the mirrored detections, centres u -> W − 1 − u.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest
from drawing import EXPOSURE, FX, FY, MARKS, draw, reading_of
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark import synth

TARGET_MARK = {
    "gray-squares-a": "gray-squares",
    "gray-squares-b": "gray-squares",
    "switch-plate": "switch-plate",
    "outlet": "outlet",
    "machine-label": "machine-label",
    "wang-two-bar": "wang-two-bar",
}


def mirrored(target: vl.Target) -> vl.Target:
    """The target of the left-right mirrored mark (see the module's docstring)."""

    def edge(e):
        return dataclasses.replace(
            e, direction=-e.direction, side=None if e.side is None else -e.side
        )

    horizontal = tuple(
        dataclasses.replace(i, edges=tuple(edge(e) for e in i.edges)) for i in target.horizontal
    )
    fx, fy = target.anchor
    return dataclasses.replace(target, horizontal=horizontal, anchor=(1.0 - fx, fy))


PICK_LEVELS = 4.0
"""Log levels by which an edge's high or low can move when its pick moves by one pixel: they
are the means of the pixels 3 and 4 beside it, which the blur (sigma 0.8 px) leaves flat, so
only the noise changes (one of the two readings of 1 unit replaced, about 2 levels on the
table's steepest part, twice for ΔB)."""


def widened(target: vl.Target, by: float) -> vl.Target:
    """The target with every horizontal allowance widened by what one pixel of edge pick can
    change (``by`` = 1; -1 narrows): a distance by 1 px, a ratio's slack by 1 + its largest
    ratio px (l1 moves too), a contrast or level by :data:`PICK_LEVELS`."""

    def window(pair, grow):
        return None if pair is None else (pair[0] - by * grow, pair[1] + by * grow)

    def edge(e):
        return dataclasses.replace(
            e,
            contrast=window(e.contrast, PICK_LEVELS),
            distance=window(e.distance, 1.0),
            slack=e.slack + by * (1.0 + e.ratio[1]) if e.ratio is not None else e.slack,
            level=window(e.level, PICK_LEVELS),
        )

    horizontal = tuple(
        dataclasses.replace(i, edges=tuple(edge(e) for e in i.edges)) for i in target.horizontal
    )
    return dataclasses.replace(target, horizontal=horizontal)


def _near(detections, center):
    """The detection whose centre is nearest ``center``, or None."""
    return min(detections, key=lambda d: math.dist(d.center, center), default=None)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    target=st.sampled_from(sorted(TARGET_MARK)),
    distance=st.floats(1.5, 3.5),
    light=st.floats(0.5, 1.2),
    slant=st.floats(-20.0, 20.0),
    seed=st.integers(0, 1000),
)
def test_a_mirrored_frame_gives_the_mirrored_detections(target, distance, light, slant, seed):
    """Mirroring changes one thing: the edge pick (eq. 4-5) keeps the first of the two middle
    pixels of an even run along the scan, the other one in the mirror. So a line's find can
    differ only where one of its measures lies within one pixel's change of its allowance
    (:func:`widened`): a mark the narrowed target finds as often as the widened one is found
    alike on both sides, and the lines carrying each find lie between the two targets'."""
    frame = draw(TARGET_MARK[target], distance, illumination=light, slant=slant, seed=seed)
    width = frame.shape[1]
    one = vl.builtin_target(target)
    found = vl.Recognizer([one]).recognize(frame).detections
    flipped = vl.Recognizer([mirrored(one)]).recognize(np.ascontiguousarray(frame[:, ::-1]))
    wide = vl.Recognizer([widened(one, 1.0)]).recognize(frame).detections
    narrow = vl.Recognizer([widened(one, -1.0)]).recognize(frame).detections
    if len(wide) == len(narrow):
        assert len(found) == len(flipped.detections), (len(wide), len(narrow))
    for d in found:
        m = _near(flipped.detections, (width - 1 - d.center[0], d.center[1]))
        if m is None:
            continue
        # the sub-pixel parabola takes most, not all, of the pick's pixel back; on a slanted
        # mark the rows that carry the find may differ by one, and the roll-aware anchor
        # turns part of the across-scan difference into v
        assert abs(m.center[0] - (width - 1 - d.center[0])) < 1.0
        assert abs(m.center[1] - d.center[1]) <= 1.0
        assert abs(m.box[0] - (width - 1 - d.box[2])) < 1.0
        most, least = _near(wide, d.center), _near(narrow, d.center)
        assert most is not None
        high, low = most.lines["horizontal"], least.lines["horizontal"] if least else 0
        for lines in (d.lines["horizontal"], m.lines["horizontal"]):
            assert low <= lines <= high, (low, d.lines, m.lines, high)


def test_mirrored_target_swaps_directions_and_sides_only():
    one = vl.builtin_target("machine-label")
    two = mirrored(one)
    for a, b in zip(one.horizontal[0].edges, two.horizontal[0].edges):
        assert b.direction == -a.direction and (a.side is None or b.side == -a.side)
        assert (b.contrast, b.distance, b.ratio, b.level) == (
            a.contrast,
            a.distance,
            a.ratio,
            a.level,
        )
    assert two.vertical == one.vertical and mirrored(two) == one


def found_count(recognizer, frames, target):
    return sum(any(d.target == target for d in recognizer.recognize(f).detections) for f in frames)


@pytest.fixture(scope="module")
def recognizer():
    return vl.Recognizer(vl.builtin_targets())


@pytest.mark.parametrize(
    "mark, target",
    [("outlet", "outlet"), ("switch-plate", "switch-plate"), ("gray-squares", "gray-squares-b")],
)
def test_rolls_of_both_signs_are_found_alike_in_the_simulator(recognizer, mark, target):
    for roll in (5.0, 10.0, 15.0):
        counts = []
        for sign in (1, -1):
            frames = [
                synth.render_mark(mark, d, roll=sign * roll, illumination=light, seed=i).image
                for i, (d, light) in enumerate([(2.0, 1.0), (3.0, 0.4)])
            ]
            counts.append(found_count(recognizer, frames, target))
        assert counts == [2, 2], (target, roll, counts)


def draw_rolled(rects, distance, roll, *, light=1.0, wall=0.22, seed=0, shape=(480, 512)):
    """A mark front-on at ``distance`` turned by ``roll`` degrees counter-clockwise (as seen
    facing it), drawn with cv2 at 4x and averaged down, through the Table 4.1 response, the
    camera's blur and noise; its centre at the middle of the frame."""
    up = 4
    h, w = shape[0] * up, shape[1] * up
    canvas = np.full((h, w), wall, np.float32)
    c, s = math.cos(math.radians(roll)), math.sin(math.radians(roll))
    cu, cv = (shape[1] - 1) / 2, (shape[0] - 1) / 2
    for (x0, y0, x1, y1), refl in rects:
        face = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        x = face[:, 0] * c + face[:, 1] * s  # counter-clockwise seen facing it, y down
        y = -face[:, 0] * s + face[:, 1] * c
        pts = np.stack(
            [(cu + FX * x / distance + 0.5) * up - 0.5, (cv + FY * y / distance + 0.5) * up - 0.5],
            1,
        )
        cv2.fillPoly(canvas, [np.round(pts * 16).astype(np.int32)], float(refl), cv2.LINE_AA, 4)
    refl = cv2.resize(canvas, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)
    reading = reading_of(EXPOSURE * refl * light).astype(np.float32)
    reading = cv2.GaussianBlur(reading, (5, 3), sigmaX=0.8, sigmaY=0.5)
    reading = reading + np.random.default_rng(seed).normal(0.0, 1.0, reading.shape)
    return np.clip(np.round(reading), 0, 255).astype(np.uint8)


@pytest.mark.parametrize(
    "mark, target",
    [("outlet", "outlet"), ("switch-plate", "switch-plate"), ("gray-squares", "gray-squares-a")],
)
def test_rolls_of_both_signs_are_found_alike_when_drawn(recognizer, mark, target):
    for roll in (5.0, 10.0):
        counts = [
            found_count(
                recognizer,
                [
                    draw_rolled(MARKS[mark], d, sign * roll, seed=i)
                    for i, d in enumerate((2.0, 3.0))
                ],
                target,
            )
            for sign in (1, -1)
        ]
        assert counts == [2, 2], (target, roll, counts)


ROLL_REACH = {
    "gray-squares-a": (-12.0, 0.0),
    "gray-squares-b": (-12.0, 10.0),
    "machine-label": (-15.0, 15.0),
    "outlet": (-10.0, 10.0),
    "switch-plate": (-15.0, 15.0),
    "wang-two-bar": (-15.0, 15.0),
}
"""Target -> the rolls (deg, counter-clockwise as seen) over which its centre holds to 1.5 px
on a drawn mark. The gray squares' top row (``gray-squares-a``) rolled clockwise matches on a
band of rows that is not the one crossing both its sides, nor symmetric about its middle, and
its centre is off by up to 3.5 px; the Q3|Q4 row (``gray-squares-b``) beyond 10° clockwise
is off by 1.4 px at 11° and 2 px at 12°; the outlet's vertical find, one plug, is whole columns
wide, which beyond 10° moves its centre by up to 1.5 px."""


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    target=st.sampled_from(sorted(ROLL_REACH)),
    where=st.floats(0.0, 1.0),
    distance=st.floats(2.0, 3.0),
    light=st.floats(0.6, 1.2),
    seed=st.integers(0, 1000),
)
def test_a_rolled_mark_is_centred_on_its_true_point_and_mirrors(
    target, where, distance, light, seed
):
    """Drawn with cv2, the mark's centre at (255.5, 239.5); the mirrored frame, the mark
    rolled the other way, gives the mirrored centre to the mirrored target."""
    low, high = ROLL_REACH[target]
    roll = low + where * (high - low)
    frame = draw_rolled(MARKS[TARGET_MARK[target]], distance, roll, light=light, seed=seed)
    point = ((frame.shape[1] - 1) / 2, (frame.shape[0] - 1) / 2)
    one = vl.builtin_target(target)
    found = vl.Recognizer([one]).recognize(frame).detections
    assert found, (target, roll)
    d = min(found, key=lambda d: math.dist(d.center, point))
    assert math.dist(d.center, point) < 1.5, (target, roll, d.center)
    flipped = vl.Recognizer([mirrored(one)]).recognize(np.ascontiguousarray(frame[:, ::-1]))
    assert flipped.detections, (target, roll)
    mirror = (frame.shape[1] - 1 - point[0], point[1])
    m = min(flipped.detections, key=lambda d: math.dist(d.center, mirror))
    # The error mirrored: (ex, ey) at +roll is (-ex, ey) at -roll, to what mirroring changes:
    # the edge pick (eq. 4-5) keeps the first of the two middle pixels of an even run along
    # the scan, the other one in the mirror, so an edge, and the high and low read 3 and 4 px
    # beside it, move by up to 1 px. Where the two finds span the same rows, that is all:
    # their centres mirror to within 1 px across the scan. A roll adds rows at each end of
    # the find that cross the rolled rectangle's top or bottom side obliquely, about
    # width * tan|roll| of them; there the side's own ramp lies 3-4 px from the pick, so a
    # contrast or level at its limit passes on one side of the mirror and fails on the
    # other. Those rows come or go together, and no others do (gray-squares-b at -12
    # degrees, 2.1 m: three rows, and the two centres 1.9 px apart across the scan).
    ex = (m.center[0] - mirror[0]) + (d.center[0] - point[0])
    oblique_rows = (d.box[2] - d.box[0]) * math.tan(math.radians(abs(roll)))
    if (m.box[1], m.box[3]) == (d.box[1], d.box[3]):
        assert abs(ex) < 1.0, (target, roll, m.center, d.center)
    else:
        assert abs(m.box[1] - d.box[1]) <= oblique_rows + 1.0, (target, roll, m.box, d.box)
        assert abs(m.box[3] - d.box[3]) <= oblique_rows + 1.0, (target, roll, m.box, d.box)
    # along the scan the mirror moves nothing but those rows and the vertical find's columns
    assert abs((m.center[1] - mirror[1]) - (d.center[1] - point[1])) < 1.5, (m.center, d.center)
