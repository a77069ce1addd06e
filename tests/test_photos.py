"""The chess run on real photographs: every chessboard of ``tests/data`` found, nothing on the
portrait without one; the vertical identifier's ``min_share``, read and written."""

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

import vislandmark as vl
from vislandmark.targets import TargetFileError, load_target, parse_target, target_yaml

DATA = Path(__file__).parent / "data"


def run_recognizer(target=None):
    return vl.Recognizer([target or load_target(DATA / "chess-run.yaml")], engine="numpy")


def on_board(image, centers, scale=1.0):
    """Whether each centre lies on the 9 x 6 board of the photograph (its corners' hull, at
    ``scale``, grown by a square)."""
    ok, corners = cv2.findChessboardCorners(image, (9, 6))
    assert ok
    corners = corners.reshape(-1, 2) * scale
    square = np.median(np.linalg.norm(np.diff(corners.reshape(6, 9, 2), axis=1), axis=2))
    hull = cv2.convexHull(corners.astype(np.float32))
    return [cv2.pointPolygonTest(hull, c, True) > -square for c in centers]


def test_the_chess_run_fires_nowhere_on_the_portrait():
    """A flag behind the portrait carries runs of four alternating edges along its rows and a
    few columns of them under its stars; a board's squares carry columns over their width."""
    image = cv2.imread(str(DATA / "grace_hopper.jpg"), cv2.IMREAD_GRAYSCALE)
    assert run_recognizer().recognize(image).detections == []


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_the_chess_run_finds_every_board_and_only_on_it(scale):
    recognizer = run_recognizer()
    found = 0
    for path in sorted(DATA.glob("left*.jpg")):
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        shown = image if scale == 1 else cv2.resize(image, None, fx=scale, fy=scale)
        centers = [d.center for d in recognizer.recognize(shown).detections]
        where = on_board(image, centers, scale)
        assert all(where), path.name
        found += any(where)
    assert found >= (8 if scale == 1 else 7)


def test_min_share_is_read_written_and_only_for_vertical_identifiers():
    run = load_target(DATA / "chess-run.yaml")
    assert run.vertical[0].min_share == 0.1
    again = parse_target(yaml.safe_load(target_yaml(run)), source=run.source)
    assert again == run
    data = yaml.safe_load(target_yaml(run))
    data["horizontal"]["min_share"] = 0.1
    with pytest.raises(TargetFileError, match=r"horizontal\.min_share"):
        parse_target(data)
    data = yaml.safe_load(target_yaml(run))
    data["vertical"]["min_share"] = -1
    with pytest.raises(TargetFileError, match=r"vertical\.min_share"):
        parse_target(data)
