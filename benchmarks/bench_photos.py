"""Real photographs: the chess run on chessboards, and on photographs without a mark.

The chess run (``tests/data/chess-run.yaml``: four alternating squares along a row, exclusive,
verified down the columns) is run on the chessboard photographs of ``tests/data`` (a board is
found when a detection's centre lies on the board: inside the hull of its corners, grown by a
square) and on photographs that show no board: the sample photographs that matplotlib ships
(``grace_hopper.jpg``) and, when scikit-image is installed (``pip install scikit-image``), the
photographs among its data files. Every built-in target is run on them too. It prints, per
photograph, the detections, and the totals: false detections of the chess run, boards found,
and the built-in targets' detections on the photographs (none of them shows a built-in mark).

    python benchmarks/bench_photos.py
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

import cv2
import numpy as np
from _common import print_table

import vislandmark as vl

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"
SKIMAGE_PHOTOS = (
    "astronaut.png",
    "brick.png",
    "camera.png",
    "chelsea.png",
    "coffee.png",
    "coins.png",
    "grass.png",
    "gravel.png",
    "hubble_deep_field.jpg",
    "ihc.png",
    "moon.png",
    "motorcycle_left.png",
    "motorcycle_right.png",
    "page.png",
    "retina.jpg",
    "rocket.jpg",
    "text.png",
)
"""scikit-image's data files that are photographs (its drawings and synthetic images left out)."""


def photos_without_a_board() -> list[Path]:
    """The photographs that show no board: matplotlib's and scikit-image's, where installed."""
    out = []
    for package, names in (("matplotlib", ("grace_hopper.jpg",)), ("skimage", SKIMAGE_PHOTOS)):
        spec = importlib.util.find_spec(package)
        if spec is None or spec.origin is None:
            continue
        root = Path(spec.origin).parent
        folder = root / "mpl-data" / "sample_data" if package == "matplotlib" else root / "data"
        out += [folder / n for n in names if (folder / n).is_file()]
    return out


def on_board(image: np.ndarray, centers: list[tuple[float, float]]) -> list[bool]:
    """Whether each centre lies on the 9 x 6 board of the photograph (its corners' hull grown by
    a square)."""
    ok, corners = cv2.findChessboardCorners(image, (9, 6))
    if not ok:
        return [False] * len(centers)
    corners = corners.reshape(-1, 2)
    square = np.median(np.linalg.norm(np.diff(corners.reshape(6, 9, 2), axis=1), axis=2))
    hull = cv2.convexHull(corners)
    return [cv2.pointPolygonTest(hull, c, True) > -square for c in centers]


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    run = vl.Recognizer([vl.load_target(DATA / "chess-run.yaml")])
    builtin = vl.Recognizer(vl.builtin_targets())
    rows = []
    boards = found = board_false = 0
    for photo in sorted(DATA.glob("left*.jpg")):
        image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
        dets = run.recognize(image).detections
        where = on_board(image, [d.center for d in dets])
        boards += 1
        found += any(where)
        board_false += where.count(False)
        extra = len(builtin.recognize(image).detections)
        rows.append([photo.name, "board", len(dets), where.count(False), extra])
    false = shown = builtin_false = 0
    for photo in photos_without_a_board():
        image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
        n = len(run.recognize(image).detections)
        extra = len(builtin.recognize(image).detections)
        false += n
        builtin_false += extra
        shown += 1
        rows.append([photo.name, "no board", n, n, extra])
    print_table(
        "the chess run on real photographs",
        ["photograph", "shows", "detections", "false", "built-in targets' detections"],
        rows,
    )
    print(
        f"boards found: {found}/{boards} (detections off the board: {board_false}); "
        f"photographs without a board: {shown}, chess-run false detections {false}, built-in "
        f"targets' detections {builtin_false}"
    )


if __name__ == "__main__":
    main()
