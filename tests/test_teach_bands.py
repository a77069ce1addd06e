"""Bands of a target: identifiers that must all be found around a horizontal find, with no
other edge within their clearance beside them; read, written and checked by the recognizer."""

import dataclasses

import numpy as np
import pytest
import yaml

import vislandmark as vl
from vislandmark._engine import available
from vislandmark.targets import TargetFileError, builtin_targets, parse_target, target_yaml

EDGES = [
    {"direction": "rising", "contrast": [20, 255]},
    {"side": "right", "distance": [10, 40], "direction": "falling", "contrast": [20, 255]},
    {"side": "right", "ratio": [1.2, 1.8], "direction": "rising", "contrast": [20, 255]},
    {"side": "right", "ratio": [2.5, 3.5], "direction": "falling", "contrast": [20, 255]},
]
"""A bright card 60 px wide with a dark bar 20 px from its left side, 10 px wide, along a row."""


def card(beside: int | None = None) -> np.ndarray:
    """The card (x 40-100, y 30-70) on a dark wall, and a bright patch 8 px wide ``beside`` px
    right of its right side, over its height."""
    frame = np.full((100, 200), 40, np.uint8)
    frame[30:70, 40:100] = 200
    frame[30:70, 60:70] = 40
    if beside is not None:
        frame[30:70, 100 + beside : 108 + beside] = 200
    return frame


def target(bands: bool) -> vl.Target:
    data = {"name": "card", "horizontal": {"edges": EDGES, "exclusive": True}}
    if bands:
        data["bands"] = [
            {"axis": "rows", "clear": 0.5, "margin": 0.25, "exclusive": True, "edges": EDGES}
        ]
    return parse_target(data)


def test_a_band_rejects_a_find_with_an_edge_beside_it_within_its_clearance():
    """The clearance is half the find's width (60 px): a patch 10 px beside the card puts
    edges there and the find goes; 40 px beside, beyond it, the find stays. Without the band
    the card is found either way."""
    with_band = vl.Recognizer([target(True)], engine="numpy")
    without = vl.Recognizer([target(False)], engine="numpy")
    assert len(with_band.recognize(card()).detections) == 1
    assert len(without.recognize(card(10)).detections) == 1
    assert with_band.recognize(card(10)).detections == []
    assert len(with_band.recognize(card(40)).detections) == 1


def test_a_band_that_is_not_there_rejects_the_find():
    band = {"axis": "cols", "edges": EDGES, "margin": 0.25}  # no such sequence down a column
    data = {"name": "card", "horizontal": {"edges": EDGES}, "bands": [band]}
    assert vl.Recognizer([parse_target(data)], engine="numpy").recognize(card()).detections == []


def test_bands_are_written_and_read_back():
    taught = target(True)
    again = parse_target(yaml.safe_load(target_yaml(taught)))
    assert again.bands == taught.bands
    (band,) = again.bands
    assert (band.axis, band.clear, band.identifier.margin, band.identifier.min_lines) == (
        "rows",
        0.5,
        0.25,
        3,
    )
    assert dataclasses.replace(again, bands=()) == dataclasses.replace(taught, bands=())


def test_old_target_files_have_no_bands():
    assert all(t.bands == () for t in builtin_targets())


@pytest.mark.parametrize(
    "band, key",
    [
        ({"edges": EDGES}, "bands[0].axis"),
        ({"axis": "diagonal", "edges": EDGES}, "bands[0].axis"),
        ({"axis": "rows", "edges": EDGES, "clear": -1}, "bands[0].clear"),
        ({"axis": "rows", "edges": EDGES, "spacing": 2}, "bands[0].spacing"),
    ],
)
def test_a_bad_band_names_its_key(band, key):
    data = {"name": "card", "horizontal": {"edges": EDGES}, "bands": [band]}
    with pytest.raises(TargetFileError, match=key.replace("[", r"\[").replace("]", r"\]")):
        parse_target(data, source="card.yaml")


def test_explain_says_a_band_stopped_the_find():
    recognizer = vl.Recognizer([target(True)], engine="numpy")
    why = recognizer.explain(card(10), target(True))
    assert why.stage == "geometry" and "band" in why.message
    assert recognizer.explain(card(), target(True)).stage == "found"


@pytest.mark.skipif(not available(), reason="no Numba")
def test_both_engines_check_bands_alike():
    for beside in (None, 10, 40):
        numpy_found, numba_found = (
            vl.Recognizer([target(True)], engine=engine).recognize(card(beside)).detections
            for engine in ("numpy", "numba")
        )
        assert numpy_found == numba_found, beside
