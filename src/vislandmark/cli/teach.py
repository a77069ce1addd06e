"""``vislandmark teach``: a target file derived from an example image of the mark."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import yaml

from ..recognition.recognizer import Recognizer
from ..sources import read_image
from ..targets import load_target, parse_target
from ..teach import dim_frame, scaled_frame, target_yaml, teach_target
from ._options import (
    EXIT_OK,
    InputError,
    add_out_option,
    add_recognition_options,
    display_name,
    parse_box,
    table_from,
)

SCALES = (0.5, 0.75, 1.5)
"""Scales the taught target is tried at on the example."""
LIGHTS = (0.5, 0.3)
"""Light factors the taught target is tried at on the example."""


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "teach",
        help="derive a target file from an example image of the mark",
        description=(
            "Draw a box around a mark in an example image; the edge sequence that repeats across "
            "its rows (and columns, for the vertical identifier) becomes a target: the strongest "
            "edge is the primary one, and the distance, ratio, contrast and level allowances "
            "come from the spread across the lines plus margins for scale and light. Prints how "
            "the new target does on the example, and on it scaled and dimmed."
        ),
    )
    p.add_argument("image", metavar="IMAGE", help="an image file showing the mark")
    p.add_argument(
        "--box",
        required=True,
        metavar="X0,Y0,X1,Y1",
        help="pixels around the mark (half-open), at least 9 x 9",
    )
    p.add_argument("--name", required=True, help="the new target's name")
    add_out_option(p, "FILE", "write the target file here (default NAME.yaml)")
    p.add_argument(
        "--alternative",
        metavar="FILE",
        help="add the taught identifier as an alternative to this target file "
        "(written back, or to -o/--out)",
    )
    add_recognition_options(p, targets=False)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Teach the target, write it, and try it on the example scaled and dimmed."""
    table = table_from(args)
    frame = read_image(args.image, bits=table.bits)
    box = parse_box(args.box, "--box")
    taught = teach_target(
        frame, box, args.name, table=table, threshold=args.threshold, min_contrast=args.min_contrast
    )
    if args.alternative:
        base = load_target(args.alternative)
        taught = dataclasses.replace(base, horizontal=base.horizontal + taught.horizontal)
        out = Path(args.out or args.alternative)
    else:
        out = Path(args.out or f"{args.name}.yaml")
    text = target_yaml(taught)
    parse_target(yaml.safe_load(text), source=str(out))
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{display_name(out)}: cannot be written ({exc.strerror})") from None
    vertical = (
        f"vertical of {len(taught.vertical[0].edges)} edges"
        if taught.vertical
        else "no vertical identifier"
    )
    print(
        f"wrote {display_name(out)}: {len(taught.horizontal)} horizontal identifier(s) of "
        + "+".join(str(len(i.edges)) for i in taught.horizontal)
        + f" edges, {vertical}"
    )
    recognizer = Recognizer(
        [taught], table=table, threshold=args.threshold, min_contrast=args.min_contrast
    )
    trials = [("the example", frame)]
    trials += [(f"scaled x{s:g}", scaled_frame(frame, s)) for s in SCALES]
    trials += [(f"light x{k:g}", dim_frame(frame, table, k)) for k in LIGHTS]
    for label, image in trials:
        dets = recognizer.recognize(image).detections
        where = (
            ", ".join(
                f"({d.center[0]:.1f}, {d.center[1]:.1f}) {d.lines['horizontal']}/"
                f"{d.lines['vertical']} lines"
                for d in dets
            )
            or "not found"
        )
        print(f"  {label:<14} {where}")
    return EXIT_OK
