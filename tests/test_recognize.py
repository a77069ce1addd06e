import dataclasses
from pathlib import Path

import cv2
import drawing
import numpy as np
import pytest
from drawing import MARKS, draw, feature_truth

import vislandmark as vl
from vislandmark._engine import available
from vislandmark.recognition import Recognizer
from vislandmark.targets import builtin_target, builtin_targets, load_target, parse_target

DATA = Path(__file__).parent / "data"

# Each mark over the distances at which its smallest detail spans the 6 pixels that the blur
# (5 px across rows) and the contrast window of eq. 4-7 (pixels 3 and 4 beside an edge) need.
RANGES = {
    "gray-squares-a": (1.0, 5.5),
    "gray-squares-b": (1.0, 5.5),
    "outlet": (1.0, 5.5),
    "blackboard-corner": (3.0, 5.5),
    "switch-plate": (1.0, 3.5),
    "machine-label": (1.0, 3.5),
    "wang-two-bar": (1.0, 3.5),
}
WALLS = {"blackboard-corner": 0.80}


@pytest.fixture(scope="module")
def recognizer():
    return Recognizer(builtin_targets())


def mark_point(target, distance, slant=0.0):
    """Where a drawn mark's reference point is, pixels: its centre, the board's top-left
    corner for the corner target (the point each built-in target's anchor gives)."""
    x, y = (-0.6, -0.45) if target == "blackboard-corner" else (0.0, 0.0)
    return drawing._project(x, y, distance, slant, (255.5, 239.5))


def sweep(target):
    near, far = RANGES[target]
    for distance in np.linspace(near, far, 5):
        for light in (1.0, 0.3):
            for slant in (0.0, 20.0):
                if slant and distance < 1.5:
                    continue
                yield round(float(distance), 2), light, slant


@pytest.mark.parametrize("target", sorted(RANGES))
def test_each_builtin_target_is_found_across_distance_light_and_slant(target, recognizer):
    mark = {
        "gray-squares-a": "gray-squares",
        "gray-squares-b": "gray-squares",
        "blackboard-corner": "blackboard",
    }.get(target, target)
    for i, (distance, light, slant) in enumerate(sweep(target)):
        frame = draw(
            mark, distance, illumination=light, slant=slant, seed=i, wall=WALLS.get(target, 0.22)
        )
        found = [d for d in recognizer.recognize(frame).detections if d.target == target]
        case = f"{target} at {distance} m, light x{light}, slant {slant}"
        assert len(found) == 1, case
        truth_box, _ = feature_truth(target, distance, slant=slant)
        assert np.allclose(found[0].center, mark_point(target, distance, slant), atol=1.5), case
        x_extent = np.array(found[0].box)[[0, 2]] - np.array(truth_box)[[0, 2]]
        y_extent = np.array(found[0].box)[[1, 3]] - np.array(truth_box)[[1, 3]]
        assert np.all(np.abs(x_extent) <= 2.0), case
        # rows within the vertical blur (3 px, +-1) of the region's top and bottom may not
        # carry the whole feature
        assert np.all(np.abs(y_extent) <= 3.0), case
        assert found[0].lines["horizontal"] >= 4 and found[0].alternative == 0


def test_gray_squares_c_finds_the_turned_pattern_only(recognizer):
    upright = recognizer.recognize(draw("gray-squares", 3.0)).detections
    turned = recognizer.recognize(draw("gray-squares", 3.0, rotate=1)).detections
    assert "gray-squares-c" not in {d.target for d in upright}
    assert {"gray-squares-a", "gray-squares-b"} <= {d.target for d in upright}
    names = [d.target for d in turned]
    assert names.count("gray-squares-c") == 1
    assert "gray-squares-a" not in names and "gray-squares-b" not in names


def test_detection_carries_its_evidence():
    rec = Recognizer([builtin_target("outlet")])
    result = rec.recognize(draw("outlet", 3.0))
    (det,) = result.detections
    assert det.lines["horizontal"] >= 10 and det.lines["vertical"] >= 3
    assert det.vertical_alternative == 0
    assert det.extent[1] <= det.box[1] and det.extent[3] >= det.box[3]
    stages = ("log", "edges_rows", "matching", "clustering", "edges_cols", "vertical", "decision")
    assert tuple(result.timings) == (*stages, "total")
    assert all(result.timings[s] >= 0 for s in stages)
    assert sum(result.timings[s] for s in stages) <= result.timings["total"] + 1e-6
    assert result.shape == (480, 512) and 0 <= result.dark_fraction < 0.01
    js = det.to_json()
    assert (
        js["target"] == "outlet"
        and len(js["box"]) == 4
        and set(js["lines"]) == {"horizontal", "vertical"}
    )


@pytest.mark.parametrize(
    "frame",
    [
        np.zeros((480, 512), np.uint8),
        np.full((480, 512), 200, np.uint8),
        np.random.default_rng(1).integers(0, 256, (480, 512)).astype(np.uint8),
        draw([], 3.0, noise=3.0),
    ],
    ids=["black", "flat", "noise", "bare-wall"],
)
def test_no_detection_where_there_is_no_mark(frame, recognizer):
    assert recognizer.recognize(frame).detections == []


def test_inverted_gray_levels_are_rejected_by_the_directions(recognizer):
    """Fig. 5.4: the same spatial pattern with the opposite contrast is not the target."""
    inverted = [(rect, 0.93 - refl) for rect, refl in MARKS["wang-two-bar"]]
    frame = draw(inverted, 2.5, wall=0.08)
    assert "wang-two-bar" not in {d.target for d in recognizer.recognize(frame).detections}
    assert "wang-two-bar" in {
        d.target for d in recognizer.recognize(draw("wang-two-bar", 2.5)).detections
    }


def test_exclusive_rejects_a_pattern_with_an_extra_feature():
    """Fig. 7.3: a black spot between the bars makes it another pattern."""
    spot = [((-0.004, -0.03, 0.004, 0.03), 0.08)]
    frame = draw("wang-two-bar", 2.0, extra=spot)
    exclusive = builtin_target("wang-two-bar")
    assert exclusive.horizontal[0].exclusive
    assert Recognizer([exclusive]).recognize(frame).detections == []
    lenient = _without_exclusive(exclusive)
    (det,) = Recognizer([lenient]).recognize(frame).detections
    assert det.target == "wang-two-bar"


def _without_exclusive(target):
    import dataclasses

    ident = dataclasses.replace(target.horizontal[0], exclusive=False)
    return dataclasses.replace(target, horizontal=(ident,))


def two_outlets(distance=3.0):
    """Two outlets on one wall, 0.34 m left of the axis and 0.40 m right and 0.20 m lower."""
    rects = []
    for dx, dy in [(-0.34, 0.0), (0.40, 0.20)]:
        rects += [
            ((x0 + dx, y0 + dy, x1 + dx, y1 + dy), refl)
            for (x0, y0, x1, y1), refl in MARKS["outlet"]
        ]
    return draw(rects, distance)


def test_two_instances_are_two_detections():
    frame = two_outlets()
    dets = Recognizer([builtin_target("outlet")]).recognize(frame).detections
    assert len(dets) == 2
    expected_u = sorted(255.5 + drawing.FX * dx / 3.0 for dx in (-0.34, 0.40))
    assert np.allclose(sorted(d.center[0] for d in dets), expected_u, atol=2.0)


def test_regions_restrict_the_scan():
    frame = two_outlets()
    rec = Recognizer([builtin_target("outlet")])
    right_u = 255.5 + drawing.FX * 0.40 / 3.0
    (det,) = rec.recognize(frame, regions=[(300, 250, 460, 350)]).detections
    assert abs(det.center[0] - right_u) < 2
    assert rec.recognize(frame, regions=[(0, 0, 60, 60)]).detections == []
    with pytest.raises(ValueError, match="`regions`"):
        rec.recognize(frame, regions=[(0, 0, 600, 60)])


def test_step_three_as_the_thesis_still_finds_the_mark():
    target = builtin_target("gray-squares-a")
    coarse = dataclasses.replace(
        target, horizontal=(dataclasses.replace(target.horizontal[0], step=3, min_lines=2),)
    )
    (det,) = Recognizer([coarse]).recognize(draw("gray-squares", 2.0)).detections
    assert np.allclose(det.center, mark_point("gray-squares-a", 2.0), atol=1.5)


def test_ten_bit_frames_with_a_ten_bit_table():
    readings = np.array([255, 237, 208, 176, 148, 121, 95, 70, 47, 29, 16, 9]) * 1023 / 255
    table = vl.LogTable.from_response(readings, 255 * 2.0 ** (-np.arange(12) / 2), bits=10)
    frame8 = draw("outlet", 3.0)
    frame10 = np.round(frame8.astype(np.float64) * 1023 / 255).astype(np.uint16)
    (det,) = Recognizer([builtin_target("outlet")], table=table).recognize(frame10).detections
    assert det.target == "outlet"


def chessboard_photos():
    return sorted(DATA.glob("left0*.jpg"))


@pytest.mark.parametrize("photo", chessboard_photos(), ids=lambda p: p.stem)
def test_real_photographs_chess_run_on_the_board_and_nowhere_else(photo):
    image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
    ok, corners = cv2.findChessboardCorners(image, (9, 6))
    assert ok
    corners = corners.reshape(-1, 2)
    square = np.median(np.linalg.norm(np.diff(corners.reshape(6, 9, 2), axis=1), axis=2))
    hull = cv2.convexHull(corners)
    run = load_target(DATA / "chess-run.yaml")  # its local area reaches one square beyond
    result = Recognizer([run]).recognize(image)
    assert result.detections, photo.name
    for det in result.detections:
        assert cv2.pointPolygonTest(hull, det.center, True) > -square, (photo.name, det.center)


def test_recognizer_refuses_bad_arguments():
    with pytest.raises(TypeError, match="`targets`"):
        Recognizer([])
    with pytest.raises(TypeError, match="`targets`"):
        Recognizer(["outlet"])
    t = builtin_target("outlet")
    with pytest.raises(ValueError, match="more than once"):
        Recognizer([t, t])
    with pytest.raises(TypeError, match="`table`"):
        Recognizer([t], table="thesis")
    with pytest.raises(ValueError, match="`threshold`"):
        Recognizer([t], threshold=-1)
    rec = Recognizer([t])
    with pytest.raises(TypeError, match="dtype uint8, got float64"):
        rec.recognize(np.zeros((20, 20)))
    with pytest.raises(ValueError, match="colour image"):
        rec.recognize(np.zeros((20, 20, 3), np.uint8))


def test_tiny_frames_give_no_detection():
    rec = Recognizer(builtin_targets())
    for shape in [(1, 1), (1, 9), (9, 1), (3, 3), (8, 200)]:
        assert rec.recognize(np.full(shape, 128, np.uint8)).detections == []


def test_geometry_aspect_rejects_a_wrong_shape():
    target = builtin_target("machine-label")
    squashed = parse_target(
        {
            "name": "label-wrong-shape",
            "horizontal": {
                "edges": [
                    {"direction": "falling", "contrast": [105, 190]},
                    {
                        "side": "right",
                        "distance": [3, 150],
                        "direction": "rising",
                        "contrast": [105, 190],
                    },
                ]
            },
            "geometry": {"aspect": [3.0, 5.0]},
        }
    )
    frame = draw("machine-label", 2.0)
    assert Recognizer([target]).recognize(frame).detections
    assert Recognizer([squashed]).recognize(frame).detections == []


def test_eq_5_8_is_strict_at_a_whole_pixel_bound():
    """l1 = 100 and Rmin = 0.57: an edge 57 px from the primary is not inside (eq. 5-8)."""
    from vislandmark.extraction.edges import Edges
    from vislandmark.matching import match_identifier
    from vislandmark.targets import parse_target

    def edges_at(third):
        pos = np.array([100, 200, 100 + third], np.int32)
        order = np.argsort(pos)
        return Edges(
            np.zeros(3, np.int32),
            pos[order],
            np.array([-1, 1, -1], np.int8)[order],
            np.full(3, 200, np.float32),
            np.full(3, 100, np.float32),
            "rows",
            (1, 400),
        )

    target = parse_target(
        {
            "name": "t",
            "horizontal": {
                "edges": [
                    {"direction": "falling", "contrast": [50, 150]},
                    {
                        "side": "right",
                        "distance": [1, 300],
                        "direction": "rising",
                        "contrast": [50, 150],
                    },
                    {
                        "side": "right",
                        "ratio": [0.57, 0.6],
                        "slack": 0,
                        "direction": "falling",
                        "contrast": [50, 150],
                    },
                ]
            },
        }
    )
    ident = target.horizontal[0]
    assert len(match_identifier(edges_at(57), ident)) == 0
    assert len(match_identifier(edges_at(58), ident)) == 1
    assert len(match_identifier(edges_at(60), ident)) == 0


@pytest.mark.parametrize(
    "engine",
    ["numpy", pytest.param("numba", marks=pytest.mark.skipif(not available(), reason="no Numba"))],
)
def test_the_local_area_grows_by_margin_times_the_finds_width_on_every_side(engine):
    from vislandmark.recognition.vertical import local_areas

    refined = np.array([[100.0, 200.0, 140.0, 206.0, 120.0, 203.0], [2.0, 3.0, 12.0, 5.0, 7, 4]])
    areas = local_areas(
        refined, np.array([0, 1]), np.array([0, 0]), np.array([0.5]), (480, 512), engine=engine
    )
    # 40 px wide: 20 px on every side, whatever its 6 px height; the second clipped
    assert areas.queries.tolist() == [[0, 80, 180, 161, 227], [0, 0, 0, 18, 11]]


def test_a_stream_frame_s_json_carries_frame_and_stamp_after_the_image():
    import vislandmark as vl

    frame = vl.synth.render_lab("lab").image
    result = vl.Recognizer(vl.builtin_targets()).recognize(frame)
    plain = result.to_json("a.png", 1.25)
    stream = result.to_json("a.bag", 1.25, frame=3, stamp=12.3456789)
    assert list(stream)[:3] == ["image", "frame", "stamp"]
    assert (stream["frame"], stream["stamp"]) == (3, 12.345679)
    assert {k: v for k, v in stream.items() if k not in ("image", "frame", "stamp")} == {
        k: v for k, v in plain.items() if k != "image"
    }
    assert list(plain) == ["image", "width", "height", "detections", "elapsed_ms"]


def test_the_recognizer_s_options_are_keywords():
    with pytest.raises(TypeError, match="positional"):
        Recognizer([builtin_target("outlet")], vl.LogTable.thesis())
    with pytest.raises(TypeError, match="`table` must be a LogTable or None, got 'thesis'"):
        Recognizer([builtin_target("outlet")], table="thesis")


def test_one_detection_per_place_on_a_real_photograph():
    """On a photograph without a board (a flag behind a portrait), the chess run's finds that
    overlap on the flag's stars (four of them before they were merged: three on one place,
    centres 9 to 40 px apart) are one detection per place, carrying the lines of all."""
    image = cv2.imread(str(DATA / "grace_hopper.jpg"), cv2.IMREAD_GRAYSCALE)
    run = load_target(DATA / "chess-run.yaml")
    # without its share of columns (min_share), which keeps it off the flag
    run = dataclasses.replace(run, vertical=(dataclasses.replace(run.vertical[0], min_share=0),))
    detections = Recognizer([run]).recognize(image).detections
    assert len(detections) == 2
    a, b = (d.extent for d in detections)
    assert min(a[2], b[2]) <= max(a[0], b[0]) or min(a[3], b[3]) <= max(a[1], b[1])
    # the three finds on the stars: 8 + 7 + 6 rows, one vertical find of 6 columns
    assert detections[0].lines == {"horizontal": 21, "vertical": 6}
    assert [d.conflicts for d in detections] == [(), ()]


def _candidates(rows):
    """Candidates of one line each, (ident, n_lines) per row: what decide reads of them."""
    n = len(rows)
    return vl.recognition.clustering.Candidates(
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
        np.arange(n + 1, dtype=np.int64),
        [lines for _, lines in rows],
        [ident for ident, _ in rows],
    )


def test_decision_merges_one_targets_finds_on_one_place_and_marks_conflicts():
    from vislandmark.recognition.decision import decide

    square = parse_target(
        {
            "name": "square",
            "horizontal": {
                "edges": [
                    {"direction": "falling", "contrast": [20, 255]},
                    {"side": "right", "distance": [3, 40], "direction": "rising"}
                    | {"contrast": [20, 255]},
                ]
            },
        }
    )
    other = dataclasses.replace(square, name="other")
    # (ident, lines) and boxes: 0 the best; 1 overlaps it; 2 overlaps 1 only; 3 elsewhere;
    # 4 another target on 0's place
    rows = [(0, 9), (0, 6), (0, 5), (0, 7), (1, 4)]
    boxes = [(10, 10, 30, 20), (25, 12, 40, 22), (38, 12, 60, 22), (100, 10, 120, 20)]
    boxes.append((12, 11, 28, 19))
    refined = np.array([[*b, (b[0] + b[2]) / 2, (b[1] + b[3]) / 2, 0.0] for b in boxes])
    found = decide(_candidates(rows), refined, {}, [square, other], [(0, 0), (1, 0)])
    summary = [(d.target, d.box, d.lines["horizontal"], d.conflicts) for d in found]
    # 2 overlaps 1, not 0: 1 joined 0 first, so 2 stands alone
    assert summary == [
        ("square", (10, 10, 30, 20), 15, (3,)),
        ("square", (100, 10, 120, 20), 7, ()),
        ("square", (38, 12, 60, 22), 5, ()),
        ("other", (12, 11, 28, 19), 4, (0,)),
    ]
    assert [d.to_json()["conflicts"] for d in found] == [[3], [], [], [0]]


def test_decision_merges_finds_that_share_their_vertical_find():
    from vislandmark.recognition.decision import decide

    edges = [
        {"direction": "falling", "contrast": [20, 255]},
        {"side": "right", "distance": [3, 40], "direction": "rising", "contrast": [20, 255]},
    ]
    target = parse_target(
        {"name": "t", "horizontal": {"edges": edges}, "vertical": {"edges": edges}}
    )
    boxes = [(10, 10, 30, 14), (50, 40, 70, 44), (200, 10, 220, 14)]
    refined = np.array([[*b, (b[0] + b[2]) / 2, (b[1] + b[3]) / 2, 0.0] for b in boxes])
    # 0 and 1 apart, but they share one vertical find (the same columns, the same box),
    # counted once; 2 has a vertical find of its own
    vertical = {0: (6, 0, (40.0, 5.0, 46.0, 60.0)), 1: (6, 0, (40.0, 5.0, 46.0, 60.0))}
    vertical[2] = (5, 0, (205.0, 5.0, 210.0, 30.0))
    found = decide(_candidates([(0, 8), (0, 7), (0, 6)]), refined, vertical, [target], [(0, 0)])
    assert [(d.box, d.lines) for d in found] == [
        ((10, 10, 30, 14), {"horizontal": 15, "vertical": 6}),
        ((200, 10, 220, 14), {"horizontal": 6, "vertical": 5}),
    ]
