"""``vislandmark survey``: the map of every mark a drive saw, from a recording and its odometry."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..apps.survey import survey
from ..mapping import save_survey_plot
from ..pose import MarkMap
from ._options import (
    EXIT_OK,
    InputError,
    add_camera_option,
    add_json_option,
    add_max_pixels_option,
    add_odometry_options,
    add_prior_option,
    add_progress_option,
    add_recognition_options,
    add_sigma_option,
    add_topic_option,
    camera_from,
    display_name,
    max_pixels_from,
    odometry_from,
    open_drive,
    print_warning,
    prior_from,
    recognizer_from,
    sigma_from,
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
    add_prior_option(p, "the drive's start pose (needed without --known)")
    add_topic_option(p)
    add_odometry_options(p)
    add_camera_option(p)
    add_sigma_option(p)
    add_recognition_options(p)
    add_max_pixels_option(p)
    add_json_option(p, "the report as one JSON object")
    p.add_argument("-o", "--out", required=True, metavar="MAP", help="the map file to write (YAML)")
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="also draw the path and the marks with their 2-sigma ellipses (PNG; the plot extra)",
    )
    add_progress_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Survey the source and write the map."""
    known = MarkMap.load(args.known) if args.known else None
    prior = prior_from(args)
    if known is None and prior is None:
        raise InputError("give --known (the marks already surveyed) or --prior (the start pose)")
    out = Path(args.out)
    if out.exists():
        raise InputError(f"-o/--out {display_name(out)}: already exists")
    camera = camera_from(args)
    recognizer = recognizer_from(args, camera)
    odometry = odometry_from(args, required=True)
    if odometry is None:
        raise InputError(
            f"{display_name(args.source)}: a survey needs the drive's odometry "
            "(--odom-topic or --odom-csv)"
        )
    source, bar = open_drive(args, recognizer.table.bits, max_pixels_from(args))
    try:
        result = survey(
            source,
            known,
            camera=camera,
            recognizer=recognizer,
            odometry=odometry,
            prior=prior,
            sigma=sigma_from(args),
            on_note=print_warning,
            on_frame=lambda i: bar.update(i + 1),
        )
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
