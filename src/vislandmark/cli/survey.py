"""``vislandmark survey``: the map of every mark a drive saw, from a recording and its odometry."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..apps.survey import survey
from ..apps.track import map_targets
from ..mapping import save_survey_plot
from ..pose import MarkMap
from ._drive import add_drive_options, drive_args, odometry_from, open_recording
from ._options import (
    EXIT_OK,
    InputError,
    check_new_output,
    display_name,
    recognizer_from,
    require_plotting,
    targets_from,
    targets_with_builtins,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "survey",
        help="the map of every mark a drive saw (ROS bag, video, folder), with its std",
        description=(
            "Recognise the marks in every frame of a drive, follow each from frame to frame, "
            "and estimate every pose of the drive and every mark jointly from the bearings "
            "(and elevations, with a camera file's mount_height) and the odometry: a factor "
            "graph solved by Levenberg-Marquardt, each mark's std from its marginal "
            "(GTSAM; pip install 'vislandmark[survey]'). Writes the map (docs/formats.md, "
            "'The map file'): the --known marks unchanged, then every mark the drive placed "
            "(N1, N2, ...) with its target, x, y, height, std and the frames it was seen in. "
            "Prints the report (marks placed, their std, frames, parallax; marks left out and "
            "why), or with --json one JSON object (docs/formats.md, 'The survey report')."
        ),
        epilog="Exit status: 0 when the map was written, 2 for bad input, or when the drive "
        "cannot be placed (no --prior and the known marks do not fix it).",
    )
    p.add_argument(
        "source",
        metavar="SOURCE",
        help="a bag (.bag, .mcap, .db3, a ROS 2 bag folder), a video file, a folder or a glob "
        "pattern of images",
    )
    p.add_argument(
        "--known",
        metavar="FILE",
        help="map file of the marks already surveyed (may be left out with --prior)",
    )
    add_drive_options(
        p,
        prior="the drive's start pose (needed without --known)",
        json="the report as one JSON object",
    )
    p.add_argument("-o", "--out", required=True, metavar="MAP", help="the map file to write (YAML)")
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="also draw the path and the marks with their 2-sigma ellipses (PNG; the plot extra)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Survey the source and write the map."""
    known = MarkMap.load(args.known) if args.known else None
    drive = drive_args(args)
    if known is None and drive.prior is None:
        raise InputError("give --known (the marks already surveyed) or --prior (the start pose)")
    out = Path(args.out)
    check_new_output(out, args.force)
    if args.plot:
        require_plotting()
    recognizer = recognizer_from(args, drive.camera, _survey_targets(args, known))
    odometry = odometry_from(args, required=True)
    if odometry is None:
        raise InputError(
            f"{display_name(args.source)}: a survey needs the drive's odometry "
            "(--odom-topic or --odom-csv)"
        )
    source, bar = open_recording(args, drive, recognizer.table.bits, odometry)
    try:
        options = drive.run_options(recognizer, odometry)
        result = survey(source, known, **options, on_frame=lambda i: bar.update(i + 1))
    finally:
        bar.close()
        source.close()
    result.map.save(out)
    if args.plot:
        save_survey_plot(result, args.plot)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(result.summary())
        print(f"wrote {display_name(out)}")
    return EXIT_OK


def _survey_targets(args: argparse.Namespace, known: MarkMap | None) -> list:
    """The targets looked for: --target's (every built-in one without it), --add-target's and
    those of the known map's marks (a mark's target file, relative to the map's folder)."""
    chosen = targets_from(args)
    if known is None:
        return chosen
    try:
        mapped = map_targets(known, targets_with_builtins(args), folder=Path(args.known).parent)
    except ValueError as exc:
        raise InputError(f"--known {display_name(args.known)}: {exc}") from None
    names = {t.name for t in chosen}
    return chosen + [t for t in mapped if t.name not in names]
