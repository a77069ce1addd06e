"""``vislandmark recognize``: the targets in image files, as a table or JSON lines."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

from ..recognition.recognizer import Recognition
from ..viz import draw_detections
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    InputError,
    add_json_option,
    add_recognition_options,
    add_text_out_option,
    display_name,
    make_folder,
    open_output,
    recognize_each,
    recognizer_from,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "recognize",
        help="recognise targets in image files",
        description=(
            "Recognise targets in gray images (colour images are converted to gray). Without "
            "--target, every built-in target is searched. Prints a table per image, or with "
            "--json one JSON object per image on its own line (see docs/formats.md, 'The "
            "detection JSON line'); pixel coordinates, u to the right, v down."
        ),
        epilog="Exit status: 0 when every image was processed (with or without detections), "
        "2 for bad input; an unreadable image is reported and the others still processed.",
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (PNG, JPEG, ...)")
    add_recognition_options(p)
    add_json_option(p, "print one JSON object per image on its own line")
    add_text_out_option(p)
    p.add_argument(
        "--overlay",
        metavar="DIR",
        help="also write each image with its detections drawn into DIR, as STEM.overlay.png; "
        "images of one stem in different folders as FOLDER_STEM.overlay.png (two inputs that "
        "would still share a name are refused before any is processed)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Recognise each image; 0 when all were read, 2 when one was not."""
    recognizer = recognizer_from(args)
    names = overlay_names(args.images) if args.overlay else {}
    failed: list[str] = []
    with open_output(args.out) as out:
        for name, frame, result, elapsed in recognize_each(args.images, recognizer, failed):
            if args.json:
                print(json.dumps(result.to_json(name, elapsed)), file=out, flush=True)
            else:
                print(format_recognition(name, result, elapsed), file=out, flush=True)
            if args.overlay:
                write_overlay(Path(args.overlay) / names[name], frame, result)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def overlay_names(images: list[str]) -> dict[str, str]:
    """The overlay file name of each input: ``STEM.overlay.png``, or ``FOLDER_STEM.overlay.png``
    for stems that more than one folder has; two inputs that would still share one are
    refused."""
    stems: dict[str, set[str]] = {}
    for image in images:
        stems.setdefault(Path(image).stem, set()).add(str(Path(image).resolve().parent))
    names: dict[str, str] = {}
    given: dict[str, str] = {}
    for image in images:
        path = Path(image)
        name = f"{path.stem}.overlay.png"
        if len(stems[path.stem]) > 1:
            name = f"{path.resolve().parent.name}_{name}"
        if name in given and given[name] != image:
            raise InputError(
                f"--overlay: {display_name(given[name])} and {display_name(image)} would both be "
                f"written as {display_name(name)}; rename one, or run them separately"
            )
        given[name] = image
        names[image] = name
    return names


def write_overlay(out: Path, frame: np.ndarray, result: Recognition) -> None:
    """Write ``frame`` with ``result`` drawn to ``out`` (its folder made if need be)."""
    make_folder(out.parent, "--overlay")
    if not cv2.imwrite(str(out), draw_detections(frame, result)):
        raise InputError(f"{display_name(out)}: cannot be written")


def format_recognition(image: str, result: Recognition, elapsed_ms: float) -> str:
    """A readable table of one image's detections (pixels, milliseconds)."""
    height, width = result.shape
    count = len(result.detections)
    lines = [
        f"{display_name(image)}  ({width} x {height}, {elapsed_ms:.2f} ms, "
        f"{count} detection{'s' * (count != 1)})"
    ]
    if result.dark_fraction > 0.01:
        lines.append(
            f"  note: {100 * result.dark_fraction:.0f}% of the frame is under the "
            "table's floor (too dark to measure)"
        )
    if result.detections:
        lines.append(
            f"  {'target':<20} {'u':>8} {'v':>8}   {'box (x0, y0, x1, y1)':<28} {'lines h/v':>9}"
        )
    for d in result.detections:
        box = ", ".join(f"{v:.1f}" for v in d.box)
        lines.append(
            f"  {d.target:<20} {d.center[0]:8.2f} {d.center[1]:8.2f}   {box:<28} "
            f"{d.lines['horizontal']:>4}/{d.lines['vertical']:<4}"
        )
    return "\n".join(lines)
