"""Resuming a batch: what an output file already holds, and its error lines taken out.

An output of :func:`~vislandmark.apps.batch.run_batch` holds one JSON object per line, each
with ``"image"`` (and ``"frame"`` for a bag's frame); an error line also has ``"error"``. A last
line cut short by an interruption (no newline) is cut off; any other line that is not such an
object is refused, naming the file and the line, rather than mixing outputs.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


def scan_output(path: str | os.PathLike) -> tuple[set[str], int]:
    """The images an output file has a line for, after cutting off a cut-short last line.

    Parameters
    ----------
    path : str or path
        A JSON-lines file written by :func:`run_batch`; a missing file is an empty one.

    Returns
    -------
    images : set of str
        The ``"image"`` of every line.
    repaired : int
        Bytes removed from the end of the file (0 when its last line was whole).

    Raises
    ------
    ValueError
        A line before the last that is not an object with an ``"image"``, naming the file and
        the line number.
    """
    done, failed, repaired = scan_lines(path)
    return done | failed, repaired


def scan_lines(path: str | os.PathLike) -> tuple[set[str], set[str], int]:
    """(images with a result line, images with an error line, bytes cut off the end); a bag's
    frame is keyed ``BAG#INDEX``."""
    path = Path(path)
    if not path.exists():
        return set(), set(), 0
    data = path.read_bytes()
    *whole, tail = data.split(b"\n")  # tail: the text after the last newline, a cut-short line
    done: set[str] = set()
    failed: set[str] = set()
    for number, raw in enumerate(whole, start=1):
        key = _key_of(raw)
        if key is None:
            raise ValueError(
                f"{path}: line {number} is not a vislandmark batch line (a JSON object with "
                '"image"); give another output file, or resume=False to overwrite it'
            )
        (failed if key[1] else done).add(key[0])
    failed -= done
    good_end = len(data) - len(tail)
    repaired = len(data) - good_end
    if repaired:
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return done, failed, repaired


def drop_error_lines(path: Path, keys: set[str]) -> None:
    """Rewrite ``path`` without the error lines of ``keys`` (atomically, through a new file)."""
    lines = path.read_bytes().split(b"\n")[:-1]
    kept = [raw for raw in lines if not ((k := _key_of(raw)) and k[1] and k[0] in keys)]
    new = path.with_name(path.name + ".resume")
    new.write_bytes(b"".join(raw + b"\n" for raw in kept))
    os.replace(new, path)


def _key_of(raw: bytes) -> tuple[str, bool] | None:
    """(the line's key, whether it is an error line), or None for a line that is not ours."""
    try:
        obj = json.loads(raw)
    except ValueError:
        return None
    if not (isinstance(obj, dict) and isinstance(obj.get("image"), str)):
        return None
    key = obj["image"] if "frame" not in obj else f"{obj['image']}#{obj['frame']}"
    return key, "error" in obj
