"""The live view's options of ``track`` and ``watch``: ``--live``, ``--live-record``,
``--live-rate`` and ``--realtime``."""

from __future__ import annotations

import argparse
import math
import sys

from ..sources.frames import SourceError
from ._options import PROG, InputError, display_name

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_RATE = 10.0


def add_live_options(p: argparse.ArgumentParser) -> None:
    """``--live [HOST:]PORT``, ``--live-record FILE.mcap``, ``--live-rate N``, ``--realtime``."""
    g = p.add_argument_group("live view (pip install 'vislandmark[live]'; README, 'Live view')")
    g.add_argument(
        "--live",
        metavar="[HOST:]PORT",
        help=f"serve the frames, detections, poses and map to Foxglove (Open connection, "
        f"ws://HOST:PORT) while it runs; HOST default {DEFAULT_HOST} (this machine only), "
        f"PORT 0 any free port (said on stderr); Foxglove's usual port is {DEFAULT_PORT}",
    )
    g.add_argument(
        "--live-record",
        metavar="FILE.mcap",
        help="write the live view's channels (Foxglove schemas) as a new MCAP file, for "
        "Foxglove to open afterwards; not a ROS 2 bag (that is -o on track)",
    )
    g.add_argument(
        "--live-rate",
        type=float,
        default=DEFAULT_RATE,
        metavar="N",
        help=f"images a second at most on the live view and its recording (default "
        f"{DEFAULT_RATE:g})",
    )
    g.add_argument(
        "--realtime",
        action="store_true",
        help="play a recording at its recorded rate (by its stamps), not as fast as it runs",
    )


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` (``[::1]:PORT`` for an IPv6 host) as (host, port); InputError names
    --live and the form expected."""
    host, sep, port = text.rpartition(":")
    host = host if sep else DEFAULT_HOST
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise InputError(
            f"--live: expected [HOST:]PORT with PORT 0-65535 (e.g. 8765 or 0.0.0.0:8765), got "
            f"{text!r}"
        )
    return host, int(port)


def live_view_from(args: argparse.Namespace, mark_map=None):
    """The live view that ``--live`` / ``--live-record`` ask for, started, or None.

    The server's address goes to stderr, one line. Without the ``live`` extra, InputError
    says how to install it.
    """
    if args.live is None and args.live_record is None:
        return None
    serve = parse_address(args.live) if args.live is not None else None
    if not (0 < args.live_rate < math.inf):
        raise InputError(f"--live-rate must be a number more than 0, got {args.live_rate:g}")
    try:
        from ..apps.live import LiveView
    except ImportError as exc:
        option = "--live" if args.live is not None else "--live-record"
        raise InputError(f"{option}: {exc}") from None
    try:
        view = LiveView(mark_map, serve=serve, record=args.live_record, image_rate=args.live_rate)
    except SourceError as exc:
        raise InputError(f"--live-record: {exc}") from None
    except OSError as exc:
        raise InputError(f"--live: {exc}") from None
    if view.url is not None:
        print(
            f"{PROG}: live view on {view.url} (Foxglove: Open connection, this address)",
            file=sys.stderr,
            flush=True,
        )
    if view.record_path is not None:
        print(
            f"{PROG}: recording the live view to {display_name(view.record_path)}",
            file=sys.stderr,
            flush=True,
        )
    return view
