"""explain: the stage, criterion and edge of targets broken on purpose, and 'found'."""

import dataclasses
import json

import pytest

import vislandmark as vl
from vislandmark import synth
from vislandmark.cli import main
from vislandmark.matching import Criterion, match_identifier
from vislandmark.recognition.explain import CRITERIA, explain
from vislandmark.targets import Geometry

FRAME = synth.render_mark("outlet", 3.0)
X0, Y0, X1, Y1 = FRAME.truth[0].box
BOX = (int(X0) - 3, int(Y0) - 3, int(X1) + 4, int(Y1) + 4)
OUTLET = vl.builtin_target("outlet")


def broken(axis, k, **changes):
    idents = list(getattr(OUTLET, axis))
    edges = list(idents[0].edges)
    edges[k] = dataclasses.replace(edges[k], **changes)
    idents[0] = dataclasses.replace(idents[0], edges=tuple(edges))
    return dataclasses.replace(OUTLET, **{axis: tuple(idents)})


CASES = {
    "direction": (broken("horizontal", 0, direction=1), "matching", 0),
    "contrast": (broken("horizontal", 0, contrast=(200.0, 255.0)), "matching", 0),
    "distance": (broken("horizontal", 1, distance=(30.0, 40.0)), "matching", 1),
    "ratio": (broken("horizontal", 3, ratio=(8.0, 9.0)), "matching", 3),
    "level": (broken("horizontal", 3, level=(-50.0, -30.0)), "matching", 3),
    "min_lines": (
        dataclasses.replace(
            OUTLET, horizontal=(dataclasses.replace(OUTLET.horizontal[0], min_lines=200),)
        ),
        "clustering",
        None,
    ),
    "aspect": (dataclasses.replace(OUTLET, geometry=Geometry(aspect=(0.9, 1.4))), "geometry", None),
}


@pytest.mark.parametrize("criterion", sorted(CASES))
def test_explain_names_the_stage_criterion_and_edge_broken(criterion):
    target, stage, edge = CASES[criterion]
    why = explain(vl.Recognizer([OUTLET]), FRAME.image, target, BOX)
    assert (why.stage, why.criterion, why.edge) == (stage, criterion, edge), why.message
    assert why.value is not None and why.allowed is not None


def test_explain_finds_the_vertical_failure_and_its_area():
    target = broken("vertical", 0, contrast=(200.0, 255.0))
    why = explain(vl.Recognizer([OUTLET]), FRAME.image, target, BOX)
    assert (why.stage, why.criterion, why.edge, why.axis) == ("vertical", "contrast", 0, "vertical")
    assert "in the area (x " in why.message and why.allowed == (200.0, 255.0)


def test_explain_says_found_and_an_exclusive_failure():
    why = explain(vl.Recognizer([OUTLET]), FRAME.image, OUTLET, BOX)
    assert why.stage == "found" and why.criterion is None and why.message.startswith("found")
    # the two inner plug edges lie between the second and the third edge of this target
    inner = dataclasses.replace(OUTLET.horizontal[0], edges=OUTLET.horizontal[0].edges[:3])
    target = dataclasses.replace(
        OUTLET, horizontal=(dataclasses.replace(inner, exclusive=True),), vertical=()
    )
    why = explain(vl.Recognizer([OUTLET]), FRAME.image, target, BOX)
    assert (why.stage, why.criterion) == ("matching", "exclusive")


def test_explain_command_prints_text_and_json(tmp_path, capsys):
    import cv2

    path = tmp_path / "f.png"
    cv2.imwrite(str(path), FRAME.image)
    box = ",".join(map(str, BOX))
    assert main(["explain", str(path), "--target", "outlet", "--box", box]) == 0
    assert "outlet: found: found at" in capsys.readouterr().out
    assert main(["explain", str(path), "--target", "switch-plate", "--json"]) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[0])
    assert set(line) >= {"stage", "criterion", "edge", "value", "allowed"}
    assert line["stage"] in ("edges", "matching", "clustering", "vertical", "geometry", "found")


def test_explain_plot_is_a_png_with_a_legend(tmp_path):
    pytest.importorskip("matplotlib")
    import cv2

    path = tmp_path / "f.png"
    cv2.imwrite(str(path), FRAME.image)
    plot = tmp_path / "why.png"
    status = main(
        [
            "explain",
            str(path),
            "--target",
            "switch-plate",
            "--box",
            ",".join(map(str, BOX)),
            "--plot",
            str(plot),
        ]
    )
    assert status == 0 and cv2.imread(str(plot)).shape[:2] == (600, 900)


def test_the_recognizer_method_gives_the_function_s_answer():
    frame = vl.synth.render_lab("lab").image
    recognizer = vl.Recognizer(vl.builtin_targets())
    outlet = vl.builtin_target("outlet")
    assert recognizer.explain(frame, outlet) == explain(recognizer, frame, outlet)
    assert recognizer.explain(frame, outlet).stage == "found"


def test_a_box_whose_rows_hold_one_edge_each_is_explained_not_raised():
    import numpy as np

    frame = np.full((60, 80), 40, np.uint8)
    frame[:, 40:] = 220  # one rising edge on every row
    target = vl.builtin_target("wang-two-bar")  # three edges along a row
    why = vl.Recognizer([target]).explain(frame, target)
    assert why.stage == "matching" and why.message
    assert why.to_json("f.png")["stage"] == "matching"


def test_frames_shorter_than_five_rows_refine_their_ends_whole_on_both_engines():
    import numpy as np

    from vislandmark.recognition.clustering import subpixel

    log = np.tile(np.array([10, 10, 200, 200], np.uint8), (4, 1)).T  # 4 rows, 4 columns
    ends = subpixel(log, np.array([0, 1]), np.array([1, 2]), along="cols")
    assert ends.tolist() == [1.0, 2.0]


def relaxed(target, k, criterion):
    """``target`` with the allowance of ``criterion`` opened on edge ``k`` of its first
    horizontal identifier (the direction turned round; ``exclusive`` off for the identifier)."""
    ident = target.horizontal[0]
    if criterion is Criterion.EXCLUSIVE:
        return dataclasses.replace(
            target, horizontal=(dataclasses.replace(ident, exclusive=False),)
        )
    opened = {
        Criterion.DIRECTION: lambda e: {"direction": -e.direction},
        Criterion.CONTRAST: lambda e: {"contrast": (0.0, 255.0)},
        Criterion.DISTANCE: lambda e: {"distance": (1.0, 1000.0)},
        Criterion.RATIO: lambda e: {"ratio": (0.0, 1000.0), "slack": 1000.0},
        Criterion.LEVEL: lambda e: {"level": (-255.0, 255.0)},
    }[criterion]
    edges = list(ident.edges)
    edges[k] = dataclasses.replace(edges[k], **opened(edges[k]))
    return dataclasses.replace(target, horizontal=(dataclasses.replace(ident, edges=tuple(edges)),))


EXCLUSIVE = dataclasses.replace(
    OUTLET,
    horizontal=(
        dataclasses.replace(
            OUTLET.horizontal[0], edges=OUTLET.horizontal[0].edges[:3], exclusive=True
        ),
    ),
    vertical=(),
)


@pytest.mark.parametrize("criterion", list(Criterion), ids=str)
def test_the_criterion_explained_is_the_one_the_matcher_rejects_by(criterion):
    """The explanation names a criterion and an edge: matching itself finds nothing on the
    lines explained, and finds them once that criterion alone is opened on that edge."""
    target = EXCLUSIVE if criterion is Criterion.EXCLUSIVE else CASES[str(criterion)][0]
    why = explain(vl.Recognizer([OUTLET]), FRAME.image, target, BOX)
    assert why.criterion is criterion and why.stage == "matching", why.message
    edges = vl.extract_edges(vl.LogTable.thesis().apply(FRAME.image), roi=BOX)
    first, last = why.lines

    def lines_found(t):
        found = match_identifier(edges, t.horizontal[0], engine="numpy").line
        return {int(line) for line in found if first <= line <= last}

    assert lines_found(target) == set()
    k = why.edge if why.edge is not None else 0
    assert lines_found(relaxed(target, k, criterion)), (criterion, k, why.lines)


def test_the_explanation_s_criteria_are_the_matcher_s_then_clustering_and_geometry():
    assert CRITERIA[: len(Criterion)] == tuple(c.value for c in Criterion)
    assert CRITERIA[len(Criterion) :] == ("min_lines", "aspect")
