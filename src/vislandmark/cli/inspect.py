"""``vislandmark inspect``: one line of an image through the edge stages (thesis Fig. 6.1)."""

from __future__ import annotations

import argparse

from ..sources import read_image
from ..viz import analyse_line, format_line, save_line_plot
from ._options import (
    EXIT_OK,
    InputError,
    add_deprecated_alias,
    add_plot_size_option,
    add_recognition_options,
    add_text_out_option,
    display_name,
    in_option_terms,
    open_output,
    plot_size,
    require_plotting,
    table_from,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "inspect",
        help="one line's analysis: its edges as a table, and thesis Fig. 6.1 as a plot",
        description=(
            "Take one row (or column) of an image through the log table and the edge stages and "
            "print its edges (position in pixels, direction, high, low, contrast and level in "
            "log levels) as thesis Fig. 5.3 (d) lists them; with --plot, draw Fig. 6.1's three "
            "panels: the log gray profile, the differential profile with the threshold, the log "
            "difference of edges."
        ),
    )
    p.add_argument("image", metavar="IMAGE", help="an image file")
    line = p.add_mutually_exclusive_group(required=True)
    line.add_argument("--row", type=int, metavar="N", help="the row to analyse, pixels from 0")
    line.add_argument("--col", type=int, metavar="N", help="the column to analyse, pixels from 0")
    p.add_argument(
        "--from",
        dest="start",
        type=int,
        metavar="X0",
        default=None,
        help="first pixel along the line to list and plot (default 0)",
    )
    p.add_argument(
        "--to",
        dest="stop",
        type=int,
        metavar="X1",
        default=None,
        help="last pixel along the line to list and plot, exclusive (default: the line's end)",
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="write Fig. 6.1 to this PNG (needs the plot extra: pip install 'vislandmark[plot]')",
    )
    add_plot_size_option(p, "900x600")
    add_deprecated_alias(p, "--size", "--plot-size", "plot_size")
    add_recognition_options(p, targets=False)
    add_text_out_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print the line's edges; draw them with --plot."""
    size = plot_size(args.plot_size)
    table = table_from(args)
    frame = read_image(args.image, bits=table.bits)
    axis, index = ("rows", args.row) if args.row is not None else ("cols", args.col)
    if args.plot:
        require_plotting()
    try:
        analysis = analyse_line(
            frame,
            index,
            axis=axis,
            table=table,
            threshold=args.threshold,
            min_contrast=args.min_contrast,
        )
    except ValueError as exc:
        raise InputError(in_option_terms(exc, {"row": "--row", "col": "--col"})) from None
    span = line_span(args.start, args.stop, analysis.profile.shape[0])
    with open_output(args.out, args.force) as out:
        print(format_line(analysis, span), file=out)
        if args.plot:
            save_line_plot(analysis, args.plot, size, span)
            print(f"wrote {display_name(args.plot)}", file=out)
    return EXIT_OK


def line_span(start: int | None, stop: int | None, length: int) -> tuple[int, int]:
    """The pixels ``[start, stop)`` of a line of ``length`` pixels (None: its ends)."""
    start = 0 if start is None else start
    stop = length if stop is None else stop
    if not 0 <= start < stop <= length:
        raise InputError(f"--from {start} --to {stop}: expected 0 <= X0 < X1 <= {length}")
    return start, stop
