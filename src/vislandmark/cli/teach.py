"""``vislandmark teach``: a target file derived from examples of the mark."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ..sources import read_image
from ..targets import load_target, save_target
from ..teach import teach
from ._options import (
    EXIT_OK,
    InputError,
    add_out_option,
    add_recognition_options,
    check_new_output,
    display_name,
    parse_box,
    print_error,
    table_from,
)

EXIT_POOR = 1
"""The target was written, but it misses one of its own examples or fires outside the box."""


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "teach",
        help="derive a target file from example images of the mark",
        description=(
            "Draw a box around a mark in an example image. Every run of consecutive edges that "
            "repeats across the rows of the box is a candidate identifier; each is tried on the "
            "example, on it scaled x0.5, x0.75 and x1.5, dimmed x0.3 and rolled +-10 degrees, "
            "on clutter frames of the simulator, on every built-in target's mark but the "
            "example's, and on near-misses made from the example (inverted, mirrored, an extra "
            "feature beside it, cut short); copies of the mark elsewhere in the example are "
            "finds. The one with the fewest false detections that is found most often is kept "
            "(three or more edges, and a span across the box, preferred). The vertical "
            "identifier comes from the columns of the box, and the anchor puts the detection's "
            "centre at the box's centre. Prints the table of finds and false detections, and a "
            "note for each kind of near-miss the target still fires on."
        ),
        epilog=f"Exit status: 0 when the taught target finds each example inside its box and "
        f"nowhere else in it; {EXIT_POOR} when it does not (the file is still written, and one "
        "line on stderr says why); 2 for bad input.",
    )
    p.add_argument("image", metavar="IMAGE", nargs="?", help="an image file showing the mark")
    p.add_argument(
        "--box",
        metavar="X0,Y0,X1,Y1",
        help="pixels around the mark in IMAGE (half-open), 9 x 9 or more",
    )
    p.add_argument(
        "--example",
        action="append",
        default=[],
        metavar="IMAGE:X0,Y0,X1,Y1",
        help="a further example and its box (repeatable): the allowances widen to hold it, "
        "and it is tried as the first is",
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


def examples_from(
    args: argparse.Namespace, bits: int
) -> list[tuple[str, tuple[int, int, int, int]]]:
    """(image file, box) of IMAGE --box and of each --example."""
    out = []
    if args.image is not None or args.box is not None:
        if args.image is None or args.box is None:
            raise InputError("IMAGE and --box go together (or give --example IMAGE:X0,Y0,X1,Y1)")
        out.append((args.image, parse_box(args.box, "--box")))
    for text in args.example:
        image, sep, box = text.rpartition(":")
        if not sep or not image:
            raise InputError(f"--example {text!r}: expected IMAGE:X0,Y0,X1,Y1")
        out.append((image, parse_box(box, "--example")))
    if not out:
        raise InputError("give an example: IMAGE --box X0,Y0,X1,Y1, or --example IMAGE:X0,Y0,X1,Y1")
    return out


def run(args: argparse.Namespace) -> int:
    """Teach the target, write it, print its trials; 1 when it misses or misfires on its own
    examples."""
    table = table_from(args)
    named = examples_from(args, table.bits)
    out = Path(args.out or args.alternative or f"{args.name}.yaml")
    if args.out or not args.alternative:  # --alternative alone updates its own file
        check_new_output(out, args.force, "-o/--out" if args.out else "the target file")
    examples = [(read_image(image, bits=table.bits), box) for image, box in named]
    teaching = teach(
        examples, args.name, table=table, threshold=args.threshold, min_contrast=args.min_contrast
    )
    taught = teaching.target
    if args.alternative:
        base = load_target(args.alternative)
        taught = dataclasses.replace(base, horizontal=base.horizontal + taught.horizontal)
    try:
        save_target(taught, out)
    except OSError as exc:
        raise InputError(f"{display_name(out)}: cannot be written ({exc.strerror})") from None
    target = teaching.target
    vertical = (
        f"a vertical identifier of {len(target.vertical[0].edges)} edges"
        if target.vertical
        else "no vertical identifier"
    )
    print(
        f"wrote {display_name(out)}: a horizontal identifier of "
        f"{len(target.horizontal[0].edges)} edges, {vertical}, anchor "
        f"({target.anchor[0]:g}, {target.anchor[1]:g}); chosen among {teaching.candidates} "
        "candidates"
    )
    print(teaching.table())
    for note in teaching.unrejected:
        print(f"  note: {note}")
    problems = teaching.problems
    for problem in problems:
        print_error(f"{problem}; redraw the box round the mark, or add --example")
    return EXIT_POOR if problems else EXIT_OK
