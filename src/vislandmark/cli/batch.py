"""``vislandmark batch``: every image of a folder (or frame of a bag) into a JSON-lines file."""

from __future__ import annotations

import argparse

from ..apps import RecognizerSpec, run_batch
from ..targets import builtin_targets
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InputError,
    add_deprecated_alias,
    add_max_pixels_option,
    add_out_option,
    add_progress_option,
    add_recognition_options,
    add_topic_option,
    display_name,
    escape_lines,
    max_pixels_from,
    print_error,
    targets_from,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "batch",
        help="recognise every image of a folder on all cores into a JSON-lines file",
        description=(
            "Recognise every image of a folder or glob pattern (natural order) on all cores, "
            "or on a Dask cluster, writing one line per image to -o/--out in input order: "
            'recognize --json\'s object, or {"image": PATH, "error": MESSAGE} for an image '
            "that cannot be read (see docs/formats.md, 'The detection JSON line'). A ROS bag "
            "is read frame by frame in one process, each line with frame and stamp. Resumable: "
            "a rerun skips the images already in the output, tries again those whose line is "
            "an error, and repairs a last line cut short by an interruption. The pool is sized "
            "to the job: a few images are timed first, and a small job runs in one process."
        ),
        epilog="Exit status: 0 when every image was processed, 2 for bad input or unreadable "
        "images, 130 when interrupted (run again to resume).",
    )
    p.add_argument(
        "inputs",
        metavar="FOLDER_OR_GLOB",
        help="a folder or a glob pattern of images, or a bag (.bag, .mcap, .db3, a ROS 2 folder)",
    )
    add_topic_option(p)
    add_out_option(p, "FILE", "the JSON-lines file to write (required)", force=False)
    add_deprecated_alias(p, "--output", "-o/--out", "out")
    add_recognition_options(p)
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="most processes (default: every core; fewer when the job is small)",
    )
    p.add_argument(
        "--no-resume",
        action="store_true",
        help="start the output afresh instead of skipping the images it already has",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run on this Dask scheduler (as tcp://host:8786); needs vislandmark[dask] and the "
        "images on a file system the workers share",
    )
    add_max_pixels_option(p)
    add_progress_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Recognise the images into the output; print the summary."""
    if args.out is None:
        raise InputError("-o/--out: required, the JSON-lines file to write")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be 1 or more, got {args.workers}")
    targets_from(args)  # a doubled target name is refused naming its two options
    names = tuple(args.target or ())
    if args.add_target:
        names = (names or tuple(t.name for t in builtin_targets())) + tuple(args.add_target)
    spec = RecognizerSpec(names, args.table, args.threshold, args.min_contrast)
    summary = run_batch(
        args.inputs,
        spec,
        args.out,
        workers=args.workers,
        resume=not args.no_resume,
        progress=args.progress,
        dask=args.dask,
        topic=args.topic,
        max_pixels=max_pixels_from(args),
    )
    print(escape_lines(summary.format()), flush=True)
    if summary.interrupted:
        return EXIT_INTERRUPTED
    if summary.errors:
        print_error(
            f"{len(summary.errors)} of {summary.images} images could not be processed; their "
            f"lines in {display_name(summary.output)} say why"
        )
        return EXIT_BAD_INPUT
    return EXIT_OK
