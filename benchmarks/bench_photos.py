"""Real photographs: the chess run on chessboards, and on photographs without a mark.

The chess run (``tests/data/chess-run.yaml``: four alternating squares along a row, exclusive,
verified down the columns) is run on the chessboard photographs of ``tests/data`` (a board is
found when a detection's centre lies on the board: inside the hull of its corners, grown by a
square) and on photographs that show no board: the sample photographs that matplotlib ships
(``grace_hopper.jpg``) and, when scikit-image is installed (``pip install scikit-image``), the
photographs among its data files. Every built-in target is run on them too. It prints, per
photograph, the detections, and the totals: false detections of the chess run, boards found,
and the built-in targets' detections on the photographs (none of them shows a built-in mark).

    python benchmarks/bench_photos.py [--boards DIR] [--pattern 9x6] [--photos DIR]

``--boards`` takes the board photographs from a folder (every .jpg and .png in it; by default
``tests/data/left*.jpg``), ``--pattern`` the boards' inner corners (columns x rows, for
OpenCV's corner finder), ``--photos`` adds a folder of photographs without a board.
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


def on_board(
    image: np.ndarray, centers: list[tuple[float, float]], pattern: tuple[int, int] = (9, 6)
) -> list[bool]:
    """Whether each centre lies on the board of the photograph, of ``pattern`` (columns, rows)
    inner corners (its corners' hull grown by a square)."""
    ok, corners = cv2.findChessboardCorners(image, pattern)
    if not ok:
        return [False] * len(centers)
    corners = corners.reshape(-1, 2)
    grid = corners.reshape(pattern[1], pattern[0], 2)
    square = np.median(np.linalg.norm(np.diff(grid, axis=1), axis=2))
    hull = cv2.convexHull(corners)
    return [cv2.pointPolygonTest(hull, c, True) > -square for c in centers]


def folder(text: str) -> Path:
    path = Path(text)
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: no such folder")
    return path


def pattern_size(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected COLUMNSxROWS such as 9x6, got {text!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError(f"expected 2 or more corners each way, got {text!r}")
    return cols, rows


def photographs(path: Path) -> list[Path]:
    """The .jpg and .png files of a folder, sorted."""
    return sorted(p for p in path.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--boards", type=folder, help="a folder of board photographs")
    parser.add_argument("--pattern", type=pattern_size, default=(9, 6), help="inner corners")
    parser.add_argument("--photos", type=folder, help="a folder of photographs without a board")
    args = parser.parse_args()
    run = vl.Recognizer([vl.load_target(DATA / "chess-run.yaml")])
    builtin = vl.Recognizer(vl.builtin_targets())
    rows = []
    boards = found = board_false = 0
    board_photos = photographs(args.boards) if args.boards else sorted(DATA.glob("left*.jpg"))
    for photo in board_photos:
        image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
        if image is None:
            continue
        dets = run.recognize(image).detections
        where = on_board(image, [d.center for d in dets], args.pattern)
        boards += 1
        found += any(where)
        board_false += where.count(False)
        extra = len(builtin.recognize(image).detections)
        rows.append([photo.name, "board", len(dets), where.count(False), extra])
    false = shown = builtin_false = 0
    others = photos_without_a_board() + (photographs(args.photos) if args.photos else [])
    for photo in others:
        image = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
        if image is None:
            continue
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
