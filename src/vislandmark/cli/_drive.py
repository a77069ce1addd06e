"""The options of the commands over a recorded drive (``track``, ``survey``): the recording,
its odometry, its stamps and its camera."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from .._progress import ProgressBar
from ..pose import Camera, Pose
from ..sources import is_bag, open_source, read_odometry
from ..tracking.integrity import DEFAULT_RISK
from ._options import (
    PROG,
    InputError,
    add_camera_option,
    add_force_option,
    add_json_option,
    add_max_pixels_option,
    add_prior_option,
    add_progress_option,
    add_recognition_options,
    add_sigma_option,
    add_topic_option,
    display_name,
    max_pixels_from,
    print_warning,
    prior_from,
    sigma_from,
)


def add_odometry_options(p: argparse.ArgumentParser) -> None:
    """--odom-topic T | --odom-csv FILE: where the drive's odometry is."""
    odom = p.add_mutually_exclusive_group()
    odom.add_argument(
        "--odom-topic",
        metavar="T",
        help="the bag's nav_msgs/Odometry topic (default: its only one; none: no odometry)",
    )
    odom.add_argument(
        "--odom-csv",
        metavar="FILE",
        help="odometry as CSV: header stamp,x,y,heading (seconds, metres, metres, degrees)",
    )


def odometry_from(args: argparse.Namespace, *, required: bool = False):
    """The odometry ``--odom-csv`` or ``--odom-topic`` name for ``args.source``, or None (a
    bag without an odometry topic is said in one line, unless ``required``)."""
    if args.odom_csv:
        return read_odometry(args.odom_csv)
    if args.odom_topic == "none":
        return None
    if not is_bag(args.source):
        if args.odom_topic:
            raise InputError(
                f"--odom-topic {args.odom_topic}: {display_name(args.source)} is not a bag "
                "(give --odom-csv, or --odom-topic none)"
            )
        return None
    try:
        return read_odometry(args.source, args.odom_topic)
    except OSError as exc:
        if args.odom_topic is None and "no odometry topic" in str(exc) and not required:
            print_warning(f"{display_name(args.source)}: no odometry topic; going without")
            return None
        raise


def open_drive(args: argparse.Namespace, bits: int, max_pixels: int):
    """The recording ``args.source`` (``--topic``, ``--fps``) opened, and its progress bar on
    stderr (``--progress``)."""
    fps = getattr(args, "fps", None)
    if fps is not None and not 0 < fps < float("inf"):
        raise InputError(f"--fps {fps}: expected frames per second > 0")
    try:
        source = open_source(
            args.source, bits=bits, topic=args.topic, max_pixels=max_pixels, fps=fps
        )
    except OSError as exc:
        if fps is not None and "fps is for image files" in str(exc):
            raise InputError(
                f"--fps: {display_name(args.source)} is not a folder of images; its frames "
                "carry their own stamps"
            ) from None
        raise
    bar = ProgressBar(
        source.total,
        label=Path(source.name).name or source.name,
        enabled=args.progress,
        stream=sys.stderr,
    )
    return source, bar


def add_fps_option(p: argparse.ArgumentParser) -> None:
    """--fps N: the frame rate of a folder of images, which carries no stamps."""
    p.add_argument(
        "--fps",
        type=float,
        metavar="N",
        help="frames per second of a folder of images (image files carry no recording time): "
        "frame i is stamped i / N seconds; without it a folder's frames are stamped with when "
        "they are read",
    )


def check_drive_stamps(source, odometry, name: str) -> None:
    """One warning line when the frames' stamps cannot be the recording's: a folder of images
    stamped with when each is read (no --fps, no stamps for names), or frames whose stamps lie
    outside the odometry's time span."""
    if source.kind != "images":
        return
    if source.stamps is None:
        print_warning(
            f"{display_name(name)}: image files carry no recording time, so each frame is "
            "stamped with when it is read, not when it was taken; give --fps (the recording's "
            "frame rate), or name the files by their stamps in seconds"
        )
        return
    if odometry is None or not source.stamps:
        return
    first, last = min(source.stamps), max(source.stamps)
    start, end = float(odometry.stamp[0]), float(odometry.stamp[-1])
    if last < start or first > end:
        how = f"at --fps {source.fps:g}" if source.fps else "from the file names"
        print_warning(
            f"{display_name(name)}: the frames' stamps ({first:.3f} to {last:.3f} s, {how}) lie "
            f"outside the odometry's ({start:.3f} to {end:.3f} s): they cannot be the "
            "recording's"
        )


CAMERA_BESIDE = "camera.yaml"
"""The camera file ``track`` and ``survey`` use when it is beside the recording (``demo
--drive`` writes it) and no --camera is given."""


def drive_camera_from(args: argparse.Namespace) -> tuple[Camera, str | None, bool]:
    """The camera of --camera; without it, the :data:`CAMERA_BESIDE` file beside the
    recording ``args.source``, or the thesis's; what the messages call it (None: the
    thesis's); and whether it is the file beside the recording."""
    if args.camera:
        return Camera.load(args.camera), f"--camera {display_name(args.camera)}", False
    beside = Path(args.source).parent / CAMERA_BESIDE
    if not beside.is_file() or is_bag(beside):
        return Camera.thesis(), None, False
    return Camera.load(beside), f"the camera file {display_name(beside)}", True


def add_drive_options(p: argparse.ArgumentParser, *, prior: str, json: str) -> None:
    """The options of a command over a recorded drive (``track``, ``survey``): --topic, the
    odometry, --camera, --fps, --prior (``prior`` its help), --sigma, the recognition options,
    --max-pixels, --json (``json`` its help), --progress, --force and --ranges."""
    add_topic_option(p)
    add_odometry_options(p)
    add_camera_option(p)
    add_fps_option(p)
    add_prior_option(p, prior)
    add_sigma_option(p)
    add_recognition_options(p)
    add_max_pixels_option(p)
    add_json_option(p, json)
    add_progress_option(p)
    add_force_option(p)
    p.add_argument(
        "--ranges",
        action="store_true",
        help="also measure each mark's range from its target's size (docs/formats.md, 'size'): "
        "one more measurement of the pose when tracking, of the map's scale in a survey. Off "
        "by default: a range's error is much the same in every frame (1-3 %% long on the "
        "simulator's frames), and it moves the pose or scales the map by as much",
    )


@dataclasses.dataclass(frozen=True)
class DriveArgs:
    """What the options of :func:`add_drive_options` say, checked.

    Attributes
    ----------
    camera : Camera
        --camera's, the camera file beside the recording, or the thesis's.
    camera_name : str
        What the messages call it.
    camera_beside : bool
        The camera is the file beside the recording.
    prior : Pose or None
        The --prior pose.
    sigma : float
        The bearing noise, radians.
    max_pixels : int
    ranges : bool
        --ranges: each detection's range from its target's size is measured.
    """

    camera: Camera
    camera_name: str
    prior: Pose | None
    sigma: float
    max_pixels: int
    camera_beside: bool = False
    ranges: bool = False

    def run_options(self, recognizer, odometry) -> dict:
        """The keywords ``track`` and ``survey`` take alike: camera, recognizer, odometry,
        prior, sigma, ranges, and the notes as warning lines."""
        return dict(
            camera=self.camera,
            recognizer=recognizer,
            odometry=odometry,
            prior=self.prior,
            sigma=self.sigma,
            ranges=self.ranges,
            on_note=print_warning,
        )


def drive_args(args: argparse.Namespace) -> DriveArgs:
    """The checked values of the drive options (:func:`add_drive_options`)."""
    camera, name, beside = drive_camera_from(args)
    return DriveArgs(
        camera,
        name or "the default (thesis) camera",
        prior_from(args),
        sigma_from(args),
        max_pixels_from(args),
        beside,
        args.ranges,
    )


def open_recording(args: argparse.Namespace, drive: DriveArgs, bits: int, odometry):
    """:func:`open_drive`, saying in one line on stderr that the camera is the file beside the
    recording (when it is), and one warning line when the frames' stamps cannot be the
    recording's (:func:`check_drive_stamps`)."""
    source, bar = open_drive(args, bits, drive.max_pixels)
    if drive.camera_beside:
        sys.stderr.write(
            f"{PROG}: using {drive.camera_name} beside {display_name(args.source)} (--camera "
            "chooses another)\n"
        )
    check_drive_stamps(source, odometry, args.source)
    return source, bar


def add_integrity_option(p: argparse.ArgumentParser) -> None:
    """--integrity-risk P: the chance allowed beyond a claim's protection radius."""
    p.add_argument(
        "--integrity-risk",
        type=float,
        default=DEFAULT_RISK,
        metavar="P",
        help=f"the chance allowed that the true position lies beyond a claimed pose's "
        f"protection radius (protection_m), in (0, 0.5] (default {DEFAULT_RISK:g})",
    )


def integrity_risk_from(args: argparse.Namespace) -> float:
    """The --integrity-risk value, checked."""
    if not 0 < args.integrity_risk <= 0.5:
        raise InputError(
            f"--integrity-risk {args.integrity_risk}: expected a probability in (0, 0.5]"
        )
    return float(args.integrity_risk)
