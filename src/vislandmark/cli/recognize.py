"""``vislandmark recognize``: the targets in image files, as a table or JSON lines."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

from ..recognition.recognizer import Recognition, Recognizer
from ..sources import is_bag, open_source
from ..viz import draw_detections
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    InputError,
    add_json_option,
    add_max_pixels_option,
    add_recognition_options,
    add_text_out_option,
    add_topic_option,
    display_name,
    make_folder,
    max_pixels_from,
    open_output,
    print_error,
    recognize_each,
    recognizer_from,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "recognize",
        help="recognise targets in image files (or every frame of a ROS bag)",
        description=(
            "Recognise targets in gray images (colour images are converted to gray), or in "
            "every image message of a ROS bag (the ros extra). Without --target, every built-in "
            "target is searched. Prints a table per image, or with --json one JSON object per "
            "image on its own line, with 'frame' and 'stamp' (seconds) for a bag's frames (see "
            "docs/formats.md, 'The detection JSON line'); pixel coordinates, u to the right, v "
            "down."
        ),
        epilog="Exit status: 0 when every image was processed (with or without detections), "
        "2 for bad input; an unreadable image is reported and the others still processed.",
    )
    p.add_argument(
        "images",
        nargs="+",
        metavar="IMAGE",
        help="image files (PNG, JPEG, ...), or bags (.bag, .mcap, .db3, a ROS 2 bag folder)",
    )
    add_recognition_options(p)
    add_topic_option(p)
    add_max_pixels_option(p)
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
    images = [name for name in args.images if not is_bag(name)]
    bags = len(images) < len(args.images)
    if args.topic is not None and not bags:
        raise InputError("--topic: no input is a bag")
    recognizer = recognizer_from(args, frames=None if bags else len(images))
    max_pixels = max_pixels_from(args)
    names = overlay_names(args.images) if args.overlay else {}
    if args.overlay:
        make_folder(Path(args.overlay), "--overlay")
    failed: list[str] = []
    with open_output(args.out, args.force) as out:
        for name in args.images:
            if is_bag(name):
                found = _bag_frames(name, recognizer, args.topic, max_pixels, failed)
            else:
                found = (
                    (*one, {}) for one in recognize_each([name], recognizer, failed, max_pixels)
                )
            for name, frame, result, elapsed, stream in found:
                if args.json:
                    record = result.to_json(name, elapsed, **stream)
                    print(json.dumps(record), file=out, flush=True)
                else:
                    text = (
                        f"{name} [frame {stream['frame']}, {stream['stamp']:.3f} s]"
                        if stream
                        else name
                    )
                    print(format_recognition(text, result, elapsed), file=out, flush=True)
                if args.overlay:
                    file = names[name]
                    if stream:
                        file = file.replace(".overlay.png", f"_{stream['frame']:06d}.overlay.png")
                    write_overlay(Path(args.overlay) / file, frame, result)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def _bag_frames(name: str, recognizer: Recognizer, topic, max_pixels: int, failed: list[str]):
    """(name, frame, result, elapsed ms, {frame, stamp}) of each image message of a bag; a bag
    that cannot be read is reported in one line and added to ``failed``."""
    try:
        source = open_source(name, bits=recognizer.table.bits, topic=topic, max_pixels=max_pixels)
        with source:
            for captured in source:
                start = time.perf_counter()
                result = recognizer.recognize(captured.image)
                elapsed = (time.perf_counter() - start) * 1000.0
                stream = {"frame": captured.index, "stamp": captured.timestamp}
                yield name, captured.image, result, elapsed, stream
    except (OSError, ValueError, TypeError) as exc:
        print_error(exc)
        failed.append(name)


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
