"""teach against near-misses: the example inverted, mirrored, with an extra feature beside it
and cut short; every built-in mark as a negative; copies of the mark in the example's frame as
finds, not false ones."""

import dataclasses

import cv2
import numpy as np
import pytest
from near_miss import (
    NEAR_MISSES,
    PATTERN,
    found_sweep,
    near,
    near_miss_sweep,
    near_misses_drawable,
    render,
)
from test_teach_marks import box_round

import vislandmark as vl
from vislandmark import synth
from vislandmark.cli import main
from vislandmark.teach import teach
from vislandmark.teach.near_misses import near_miss_frames


@pytest.fixture(scope="module")
def taught():
    image, truth = render(PATTERN, 3.0)
    return teach([(image, box_round(truth))], "taught-squares")


def test_the_table_shows_every_negative_with_its_false_count(taught):
    rows = {t.label: t for t in taught.trials}
    shown = taught.table().splitlines()
    near_misses = ["inverted", "mirrored left-right", "mirrored top-bottom"]
    near_misses += [f"extra feature {s}-{r}" for s in ("right", "left") for r in ("top", "bottom")]
    near_misses += [f"cut short {s}" for s in ("right", "left", "top", "bottom")]
    # every built-in target's mark but the one the example shows (gray-squares-a finds it)
    marks = [f"mark {m}" for m in synth.MARKS if m != PATTERN]
    for label in near_misses + marks:
        assert label in rows, label
        assert not rows[label].expected
        (line,) = [ln for ln in shown if ln.split("  ")[1].strip() == label]
        assert int(line.split()[-2]) == rows[label].false
    assert f"mark {PATTERN}" not in rows


def test_the_taught_pattern_is_found_and_rejects_every_near_miss(taught):
    """The quick sweep of benchmarks/bench_teach.py --near-miss: found across distance, pan,
    tilt and light; no detection of the inverted pattern, nor of the extra square beside
    either row (the bands taught from the example's rows cross both rows of squares)."""
    recognizer = vl.Recognizer([taught.target])
    sweep = found_sweep(quick=True)
    found = 0
    for i, view in enumerate(sweep):
        frame, box = render(PATTERN, *view, seed=i + 1)
        found += bool(near(recognizer.recognize(frame).detections, box))
    assert found >= 0.95 * len(sweep)
    false = dict.fromkeys(NEAR_MISSES, 0)
    with near_misses_drawable():
        for i, (mark, *view) in enumerate(near_miss_sweep(quick=True)):
            frame, _ = render(mark, *view, seed=i + 1)
            false[mark] += len(recognizer.recognize(frame).detections)
    assert false == dict.fromkeys(NEAR_MISSES, 0)
    assert not [n for n in taught.unrejected if "extra feature" in n]


def test_the_taught_bands_cross_both_rows_and_both_columns_of_squares(taught):
    """The example's row bands and column bands: the rows across the top squares and those
    across the bottom ones, the columns across the left squares and the right ones, each of
    three or more edges, with a clearance beside them."""
    bands = taught.target.bands
    assert [b.axis for b in bands].count("rows") == 2
    assert [b.axis for b in bands].count("cols") == 2
    assert all(len(b.identifier.edges) >= 3 and b.clear > 0 for b in bands)


def test_near_miss_frames_change_only_the_box_and_what_beside_it():
    image, truth = render(PATTERN, 3.0)
    box = box_round(truth)
    x0, y0, x1, y1 = box
    table = vl.LogTable.thesis()
    made = {n.label: n for n in near_miss_frames(image, box, table)}
    inside = image[y0:y1, x0:x1].astype(int)
    inverted = made["inverted"].image
    assert np.array_equal(inverted[y0:y1, x0:x1], inside.min() + inside.max() - inside)
    for label, n in made.items():
        outside = np.ones(image.shape, bool)
        rx0, ry0, rx1, ry1 = n.region
        outside[ry0:ry1, rx0:rx1] = False
        assert np.array_equal(n.image[outside], image[outside]), label
        assert not np.array_equal(n.image, image), label
    # the card's squares are not symmetric: both mirror images are near-misses
    assert np.array_equal(made["mirrored left-right"].image[y0:y1, x0:x1], inside[:, ::-1])
    right = made["extra feature right-top"]
    assert right.region[2] > x1 and right.region[0] == x0  # across the box's right side
    cut = made["cut short right"].image[y0:y1, x0:x1]
    third = round((x1 - x0) / 3)
    assert np.ptp(cut[:, -third:]) == 0 and np.array_equal(cut[:, :-third], inside[:, :-third])


def test_a_symmetric_mark_has_no_mirrored_near_miss():
    frame = synth.render_mark("wang-two-bar", 3.0, noise=0.0)
    labels = [
        n.label
        for n in near_miss_frames(frame.image, box_round(frame.truth[0].box), vl.LogTable.thesis())
    ]
    assert "mirrored left-right" not in labels and "inverted" in labels


def test_teaching_the_outlet_tries_it_on_the_two_bar_card():
    frame = synth.render_mark("outlet", 3.0)
    teaching = teach([(frame.image, box_round(frame.truth[0].box))], "my-outlet")
    labels = [t.label for t in teaching.trials]
    assert "mark wang-two-bar" in labels and "mark outlet" not in labels


def two_cards():
    """Two gray-square cards side by side on a wall 3 m ahead: the frame and their boxes."""
    cards = tuple(synth.MarkInstance(PATTERN, (3.0, y, 1.0), 180.0) for y in (0.35, -0.35))
    scene = synth.Scene(
        walls=(synth.Wall((3.0, 0.0, 1.0), 180.0, 20.0, 6.0, 0.22),), marks=cards, floor=None
    )
    frame = synth.render(scene, synth.Viewpoint(0.0, 0.0, 0.0, 1.0))
    return frame.image, [box_round(t.box) for t in frame.truth]


def test_a_second_copy_of_the_mark_in_the_example_is_a_find_not_a_false_one(tmp_path, capsys):
    image, (box, other) = two_cards()
    teaching = teach([(image, box)], "quad")
    assert teaching.problems == []
    (example,) = [t for t in teaching.trials if t.label == "example 1"]
    assert (example.found, example.false, example.copies) == (1, 0, 1)
    found = vl.Recognizer([teaching.target]).recognize(image).detections
    assert len(found) == 2 and all(len(near(found, b)) == 1 for b in (box, other))
    # on the command line: exit 0, the copy said in the table
    path = tmp_path / "two.png"
    cv2.imwrite(str(path), image)
    code = main(
        [
            "teach",
            str(path),
            "--box",
            ",".join(map(str, box)),
            "--name",
            "quad",
            "-o",
            str(tmp_path / "quad.yaml"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "1 copy of the mark outside the box" in out


def test_the_bands_are_what_rejects_an_extra_feature_beside_the_top_row(taught):
    """The example with a dark block across the side of the box beside its top row of squares
    (teach's own near-misses): the taught identifiers alone read the bottom row and fire on
    it; the bands, on none of the near-misses."""
    image, truth = render(PATTERN, 3.0)
    box = box_round(truth)
    without = vl.Recognizer([dataclasses.replace(taught.target, bands=())])
    with_bands = vl.Recognizer([taught.target])
    for n in near_miss_frames(image, box, vl.LogTable.thesis()):
        assert with_bands.recognize(n.image).detections == [], n.label
        if n.label in ("extra feature right-top", "extra feature left-top"):
            assert len(without.recognize(n.image).detections) == 1, n.label
