"""``vislandmark watch``: the targets frame by frame in a camera, a bag, a video or a folder."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys

from ..apps import watch
from ..sources import open_source, parse_size
from ._live import add_live_options, live_view_from
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InputError,
    add_json_option,
    add_max_pixels_option,
    add_progress_option,
    add_recognition_options,
    add_text_out_option,
    add_topic_option,
    escape_lines,
    max_pixels_from,
    open_output,
    print_error,
    recognizer_from,
)


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "watch",
        help="recognise targets in a live camera, a ROS bag, a video file or a folder of images",
        description=(
            "Recognise targets frame by frame in a V4L2 camera (an index or /dev/videoN), a ROS "
            "bag (.bag, .mcap, .db3 or a ROS 2 bag folder; --topic chooses the image topic, "
            "frames stamped with their header stamps), a video file, or a folder or glob "
            "pattern of images (natural order). Camera frames "
            "are converted to gray and centre-cropped, then resized, to the frame-buffer size. "
            "Prints the detections of each frame (pixels; timestamps in seconds), then a "
            "summary (frames, detections per target, frames/s, frames that could not be "
            "read). Ctrl-C stops with the summary."
        ),
        epilog="Exit status: 0 when every frame was read, 2 for bad input or unreadable frames, "
        "130 when stopped by Ctrl-C.",
    )
    p.add_argument(
        "source",
        metavar="SOURCE",
        help="camera index or /dev/videoN, a bag, a video file, a folder or a glob pattern of "
        "images",
    )
    add_topic_option(p)
    add_recognition_options(p)
    p.add_argument(
        "--every", type=int, default=1, metavar="N", help="recognise every Nth frame (default 1)"
    )
    p.add_argument("--max-frames", type=int, metavar="N", help="stop after N frames")
    p.add_argument(
        "--size",
        default="512x480",
        metavar="WxH",
        help="camera frame-buffer size, pixels (default 512x480, the thesis's)",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=5,
        metavar="N",
        help="failed camera reads retried (with backoff) before reconnecting (default 5)",
    )
    p.add_argument(
        "--no-reconnect",
        action="store_true",
        help="stop when the camera fails instead of opening it again",
    )
    add_json_option(
        p,
        "one JSON object per recognised frame (recognize --json's, with frame, the index, and "
        "stamp, seconds: a bag's header stamp, a video's position, else since the start); the "
        "summary goes to stderr",
    )
    add_max_pixels_option(p)
    add_progress_option(p)
    add_text_out_option(p)
    add_live_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Watch the source to its end (or Ctrl-C) and print the summary."""
    if args.every < 1:
        raise InputError(f"--every must be 1 or more, got {args.every}")
    if args.max_frames is not None and args.max_frames < 0:
        raise InputError(f"--max-frames must be 0 or more, got {args.max_frames}")
    if args.retries < 0:
        raise InputError(f"--retries must be 0 or more, got {args.retries}")
    try:
        size = parse_size(args.size)
    except ValueError as exc:
        raise InputError(f"--size: {exc}") from None
    recognizer = recognizer_from(args)
    source = open_source(
        args.source,
        size,
        recognizer.table.bits,
        retries=args.retries,
        reconnect=not args.no_reconnect,
        topic=args.topic,
        max_pixels=max_pixels_from(args),
    )
    try:
        view = live_view_from(args)
    except BaseException:
        source.close()
        raise
    with _closing(view):
        summary = _watch(args, source, recognizer, view)
    if summary.interrupted:
        return EXIT_INTERRUPTED
    if summary.error:
        print_error(summary.error)
        return EXIT_BAD_INPUT
    if summary.dropped:
        first = summary.dropped[0]
        print_error(
            f"{summary.corrupt} frames could not be read; frame {first.index}: {first.reason}"
        )
        return EXIT_BAD_INPUT
    return EXIT_OK


def _watch(args, source, recognizer, view):
    """Watch ``source``, printing each recognised frame, then the summary; the summary."""
    with open_output(args.out, args.force) as out:

        def on_result(frame, result, elapsed_ms) -> None:
            if args.json:
                record = result.to_json(
                    frame.name, elapsed_ms, frame=frame.index, stamp=frame.timestamp
                )
                print(json.dumps(record), file=out, flush=True)
            elif result.detections:
                found = ", ".join(
                    f"{d.target} ({d.center[0]:.1f}, {d.center[1]:.1f})" for d in result.detections
                )
                line = f"frame {frame.index} ({frame.timestamp:.3f} s): {found}"
                print(line, file=out, flush=True)

        summary = watch(
            source,
            recognizer,
            every=args.every,
            max_frames=args.max_frames,
            on_result=on_result,
            on_frame=None if view is None else view.on_frame,
            realtime=args.realtime,
            progress=args.progress,
        )
        print(escape_lines(summary.format()), file=sys.stderr if args.json else out, flush=True)
    return summary


def _closing(view):
    """``view`` closed at the end of the block (nothing when None)."""
    return contextlib.nullcontext() if view is None else contextlib.closing(view)
