"""``vislandmark explain``: why a target is (not) found in an image, stage by stage."""

from __future__ import annotations

import argparse
import json

from ..recognition.explain import explain
from ..sources import read_image
from ..targets import resolve_target
from ..viz import plot_explanation
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    InputError,
    add_json_option,
    add_plot_options,
    add_recognition_options,
    add_text_out_option,
    display_name,
    in_option_terms,
    open_output,
    parse_box,
    plot_size,
    print_error,
    recognizer_from,
    require_plotting,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "explain",
        help="why a target is not found: the stage it stops at and the criterion that fails",
        description=(
            "Take each image through the stages of recognition for one target (within --box, "
            "or the whole frame) and say how far the best candidate got: the first stage "
            "nothing passes (edges, matching, clustering, vertical, geometry) and the first "
            "criterion that failed, with the measured value and the allowed range, or 'found'. "
            "Edges are numbered from 1, the primary edge, in the text, and from 0 in --json "
            "(as the target file's edges[0]). Give exactly one --target."
        ),
        epilog="Exit status: 0 when every image was explained (found or not), 2 for bad input.",
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files")
    add_recognition_options(p)
    p.add_argument("--box", metavar="X0,Y0,X1,Y1", help="where the mark is, pixels (half-open)")
    add_json_option(
        p,
        "one JSON object per image on its own line: image, target, stage, criterion, edge, "
        "value, allowed, message, axis, alternative, lines, area",
    )
    add_plot_options(
        p,
        "draw the box with each row coloured by the criterion that stopped the search there, "
        "to a PNG (one image)",
        "900x600",
    )
    add_text_out_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Explain each image; 0 when all were read, 2 when one was not."""
    if args.plot and len(args.images) > 1:
        raise InputError("--plot draws one image; give one IMAGE")
    size = plot_size(args.plot_size)
    if args.plot:
        require_plotting()
    if not args.target or len(args.target) != 1:
        raise InputError("explain takes one --target NAME_OR_FILE")
    target = resolve_target(args.target[0])
    recognizer = recognizer_from(args, frames=len(args.images))
    box = parse_box(args.box, "--box") if args.box else None
    failed = False
    with open_output(args.out, args.force) as out:
        for name in args.images:
            try:
                frame = read_image(name, bits=recognizer.table.bits)
                why = explain(recognizer, frame, target, box)
            except (ValueError, TypeError) as exc:
                print_error(in_option_terms(exc, {"box": "--box"}))
                failed = True
                continue
            if args.json:
                print(json.dumps(why.to_json(name), ensure_ascii=False), file=out, flush=True)
            else:
                print(f"{display_name(name)}: {target.name}: {why.stage}: {why.message}", file=out)
            if args.plot:
                plot_explanation(frame, why, args.plot, size)
                if not args.json:
                    print(f"wrote {display_name(args.plot)}", file=out)
    return EXIT_BAD_INPUT if failed else EXIT_OK
