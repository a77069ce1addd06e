"""``vislandmark targets``: the built-in targets, one in detail, or the file format."""

from __future__ import annotations

import argparse
import json

from ..targets import builtin_targets, resolve_target, target_schema
from ..viz import format_target, plot_target
from ._options import (
    EXIT_OK,
    InputError,
    add_plot_options,
    add_text_out_option,
    display_name,
    open_output,
    plot_size,
    require_plotting,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "targets",
        help="list the built-in targets, show one, or print the file format",
        description=(
            "List the built-in targets, show one in detail, or print the JSON Schema of the "
            "target file (see docs/formats.md, 'The target file')."
        ),
    )
    p.add_argument(
        "--schema", action="store_true", help="print the JSON Schema of the target file format"
    )
    p.add_argument(
        "--show",
        metavar="NAME_OR_FILE",
        help="show one target as the thesis's processing dialogue does (Fig. 5.2, "
        "5.5): every edge's side, distance (pixels) or ratio, direction, contrast and level "
        "(log levels)",
    )
    add_plot_options(
        p, "with --show, draw the ideal profile with its tolerances to a PNG", "900x500"
    )
    add_text_out_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print the list, one target, or the schema."""
    if args.plot and not args.show:
        raise InputError("--plot goes with --show NAME")
    size = plot_size(args.plot_size)
    if args.plot:
        require_plotting()
    with open_output(args.out, args.force) as out:
        if args.schema:
            print(json.dumps(target_schema(), indent=2, ensure_ascii=False), file=out)
        elif args.show:
            target = resolve_target(args.show)
            print(format_target(target), file=out)
            if args.plot:
                plot_target(target, args.plot, size)
                print(f"wrote {display_name(args.plot)}", file=out)
        else:
            for t in builtin_targets():
                edges = "+".join(str(len(i.edges)) for i in t.horizontal)
                vertical = "+".join(str(len(i.edges)) for i in t.vertical) or "-"
                print(f"{t.name:<20} edges h {edges:<5} v {vertical:<5} {t.description}", file=out)
    return EXIT_OK
