"""``vislandmark track``: a pose for every frame of a recording (a bag, a video, a folder)."""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

from ..apps.interrupt import FrameInterrupt
from ..apps.pacing import paced
from ..apps.track import map_targets, track, write_track
from ..pose import MarkMap
from ._drive import (
    add_drive_options,
    add_integrity_option,
    drive_args,
    integrity_risk_from,
    odometry_from,
    open_recording,
)
from ._live import add_live_options, live_view_from
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InputError,
    check_new_output,
    display_name,
    print_error,
    recognizer_from,
    targets_with_builtins,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "track",
        help="a pose for every frame of a recorded drive (ROS bag, video, folder), with odometry",
        description=(
            "Recognise the marks in every frame of a recording and follow the vehicle's pose "
            "with the map: each frame's detections are associated with the marks jointly, pose "
            "hypotheses move with the odometry between frames (nav_msgs/Odometry from the "
            "bag, or --odom-csv) and are updated by every bearing (and elevation, with a "
            "camera file's mount_height and the marks' heights), so that frames with one or "
            "two marks keep a pose. Without --prior the track starts from the frames "
            "themselves. Where repeated marks leave several poses possible, no pose is "
            "claimed: the frame says 'ambiguous' and how many poses fit, until the data tells "
            "them apart. Prints one line per frame (metres, degrees), or with --json one JSON "
            "object per frame (docs/formats.md, 'The track JSON line'): stamp (seconds), "
            "frame (index), state, method, pose (as locate --json prints it, or null), "
            "hypotheses (how many poses fit), candidates (their poses and probabilities when "
            "no pose is claimed), marks (the detections used, with their map id) and unused "
            "(the others, with the reason). -o writes the poses and detections as a bag that "
            "rviz2 or Foxglove replay beside the camera topic."
        ),
        epilog="The summary line counts the frames with a pose, the ambiguous ones and those "
        "without (before the start, or lost). Exit status: 0 when every frame was read, 2 for "
        "bad input or unreadable frames, 130 when stopped by Ctrl-C.",
    )
    p.add_argument(
        "source",
        metavar="SOURCE",
        help="a bag (.bag, .mcap, .db3, a ROS 2 bag folder), a video file, a folder or a glob "
        "pattern of images",
    )
    p.add_argument(
        "--map",
        required=True,
        metavar="FILE",
        help="YAML map of the marks (see docs/formats.md, 'The map file')",
    )
    add_drive_options(
        p,
        prior="start pose (default: found from the frames)",
        json="one JSON object per frame on its own line",
    )
    p.add_argument(
        "-o",
        "--out",
        metavar="BAG",
        help="also write the track as a new bag: NAME.bag a ROS 1 file; NAME.mcap one MCAP "
        "file; NAME.db3 a ROS 2 bag folder NAME with sqlite3 storage; any other NAME a ROS 2 "
        "bag folder of that name with MCAP storage; with geometry_msgs/"
        "PoseWithCovarianceStamped on /vislandmark/pose and visualization_msgs/ImageMarker "
        "on /vislandmark/detections; written whole when the drive ends or Ctrl-C stops it",
    )
    add_integrity_option(p)
    add_live_options(p)
    p.set_defaults(run=run)


def _out_format(path: str) -> tuple[str, str | None]:
    """(bag path, format) for -o: ``.bag`` ROS 1, ``.db3`` a sqlite3 folder, ``.mcap`` one
    MCAP file, else an MCAP bag folder."""
    p = Path(path)
    if p.suffix.lower() == ".bag":
        return path, "rosbag1"
    if p.suffix.lower() == ".db3":
        return os.fspath(p.with_suffix("")), "rosbag2"
    return path, "mcap"


def run(args: argparse.Namespace) -> int:
    """Track the source to its end and print a line per frame."""
    mark_map = MarkMap.load(args.map)
    drive = drive_args(args)
    risk = integrity_risk_from(args)
    try:
        targets = map_targets(mark_map, targets_with_builtins(args), folder=Path(args.map).parent)
    except ValueError as exc:
        raise InputError(f"--map {display_name(args.map)}: {exc}") from None
    recognizer = recognizer_from(args, drive.camera, targets)
    odometry = odometry_from(args)
    out_path, out_format = _out_format(args.out) if args.out else (None, None)
    check_new_output(out_path, args.force)
    if out_path is not None and args.force:
        _remove(Path(out_path))
    source, bar = open_recording(args, drive, recognizer.table.bits, odometry)
    try:
        view = live_view_from(args, mark_map)
    except BaseException:
        bar.close()
        source.close()
        raise
    counts = {"frames": 0, "posed": 0, "ambiguous": 0}
    start = time.perf_counter()
    stop = FrameInterrupt()

    def records():
        options = drive.run_options(recognizer, odometry)
        frames = paced(source) if args.realtime else source
        on_record = None if view is None else view.on_record
        for rec in track(
            frames,
            mark_map,
            **options,
            camera_name=drive.camera_name,
            on_record=on_record,
            integrity_risk=risk,
        ):
            counts["frames"] += 1
            counts["posed"] += rec.pose is not None
            counts["ambiguous"] += rec.state == "ambiguous"
            if args.json:
                print(json.dumps(rec.to_json()), flush=True)
            else:
                print(format_record(rec), flush=True)
            bar.update(rec.frame + 1)
            yield rec
            if stop.requested:
                return

    written = False
    try:
        with stop:
            if out_path is not None:
                write_track(records(), out_path, out_format, integrity_risk=risk)
                written = True
            else:
                for _ in records():
                    pass
    except KeyboardInterrupt:  # a second Ctrl-C: the bag, if any, is not written
        stop.requested = True
    finally:
        bar.close()
        source.close()
        if view is not None:
            view.close()
    print(
        _summary(args, counts, time.perf_counter() - start, stop.requested, written, out_path),
        file=sys.stderr if args.json else sys.stdout,
        flush=True,
    )
    return _exit_status(stop.requested, source.dropped)


def _exit_status(interrupted: bool, dropped) -> int:
    """The command's exit status: interrupted, some frames unreadable (said in one line), or
    done."""
    if interrupted:
        return EXIT_INTERRUPTED
    if dropped:
        first = dropped[0]
        print_error(
            f"{sum(d.count for d in dropped)} frames could not be read; frame "
            f"{first.index}: {first.reason}"
        )
        return EXIT_BAD_INPUT
    return EXIT_OK


def _remove(path: Path) -> None:
    """Remove the output --force replaces: a bag file, or a bag folder."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif os.path.lexists(path):
        path.unlink()


def _summary(args, counts: dict, elapsed: float, interrupted: bool, written: bool, out_path):
    """The last line: frames with a pose, ambiguous, without; the speed; the bag written."""
    rate = counts["frames"] / elapsed if elapsed > 0 else 0.0
    without = counts["frames"] - counts["posed"] - counts["ambiguous"]
    summary = (
        f"{display_name(args.source)}: {counts['frames']} frames, {counts['posed']} with a pose, "
        f"{counts['ambiguous']} ambiguous, {without} without, in {elapsed:.2f} s "
        f"({rate:.0f} frames/s)"
    )
    if interrupted:
        summary += "; stopped by Ctrl-C"
    if written:
        summary += f"; wrote {display_name(out_path)}"
    elif out_path is not None:
        summary += f"; {display_name(out_path)} not written"
    return summary


def format_record(rec) -> str:
    """One frame's pose as a line: stamp (s), method, x, y (m), heading (degrees), marks."""
    head = f"frame {rec.frame} ({rec.stamp:.3f} s) {rec.method:<9}"
    if rec.pose is None and rec.state == "ambiguous":
        best = rec.hypotheses[0]
        return (
            f"{head} no pose: {rec.poses_fit} poses fit; the likeliest "
            f"(p {rec.probabilities[0]:.2f}) x {best.x:.3f} m, y {best.y:.3f} m, heading "
            f"{math.degrees(best.heading):.2f}°"
        )
    if rec.pose is None:
        why = next((r for r in rec.reasons if r), f"{rec.state}, no detections")
        return f"{head} no pose: {why}"
    p = rec.pose
    sx, sy, sh = p.std
    used = ", ".join(m.id for m in rec.marks if m is not None) or "-"
    unused = len(rec.detections) - len(rec.used)
    protection = "" if rec.protection_m is None else f", within {rec.protection_m:.3f} m"
    return (
        f"{head} x {p.x:.3f} ± {sx:.3f} m, y {p.y:.3f} ± {sy:.3f} m{protection}, heading "
        f"{math.degrees(p.heading):.2f} ± {math.degrees(sh):.2f}°; marks {used}"
        + (f" ({unused} detections unused)" if unused else "")
    )
