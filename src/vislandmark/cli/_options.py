"""The commands' shared vocabulary: options, their parsing, exit codes and the one error line."""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TextIO

import numpy as np

from .._engine import engine_for
from ..extraction.logtable import LogTable
from ..pose import DEFAULT_SIGMA, Camera, Pose
from ..recognition.recognizer import Recognition, Recognizer
from ..sources import MAX_PIXELS, read_image
from ..targets import Target, builtin_targets, resolve_target

EXIT_OK = 0
"""Every input was processed."""
EXIT_BAD_INPUT = 2
"""Bad input: a bad argument, or a file that cannot be read or written."""
EXIT_INTERRUPTED = 130
"""Stopped by Ctrl-C (128 + SIGINT)."""

PROG = "vislandmark"


class InputError(Exception):
    """Bad input named by the message; the command prints it on one line and exits 2."""


# ---------------------------------------------------------------------------------------------
# Printing


def escape(text: object) -> str:
    """``text`` with every non-printable character written as its Python escape (``\\x1b``,
    ``\\r``, ``\\n``, ``\\udcff``), so that it is one line that cannot move the cursor."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def escape_lines(text: str) -> str:
    """Several lines, each escaped as :func:`escape` does."""
    return "\n".join(escape(line) for line in str(text).split("\n"))


def display_name(path: str | Path) -> str:
    """A file name as the commands print it: control characters escaped (see :func:`escape`)."""
    return escape(path)


def in_option_terms(error: object, options: dict[str, str]) -> str:
    """A library error's message with each ``The parameter `NAME``` it names written as the
    command-line option ``options[NAME]`` that gave it (``{"box": "--box"}``)."""
    text = str(error)
    for name, option in options.items():
        text = text.replace(f"The parameter `{name}`", option)
    return text


def print_error(message: object) -> None:
    """Write ``vislandmark: error: MESSAGE`` on stderr as one escaped line."""
    sys.stderr.write(f"{PROG}: error: {escape(message)}\n")
    sys.stderr.flush()


def print_warning(message: object) -> None:
    """Write ``vislandmark: warning: MESSAGE`` on stderr as one escaped line."""
    sys.stderr.write(f"{PROG}: warning: {escape(message)}\n")
    sys.stderr.flush()


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2, and which
    takes a value that starts like a negative number (``--prior -0.5,1,3``) as the value."""

    def error(self, message: str) -> None:  # noqa: D102
        print_error(f"{message} (see '{self.prog} --help')")
        sys.exit(EXIT_BAD_INPUT)

    def parse_known_args(self, args=None, namespace=None):  # noqa: D102
        words = sys.argv[1:] if args is None else list(args)
        return super().parse_known_args(join_negative_values(words), namespace)


NEGATIVE_VALUE = re.compile(r"^-\.?\d[\d.eE+-]*(,\s*-?\.?\d[\d.eE+-]*)*,?$")
"""A word that is numbers separated by commas, the first negative (``-0.5,1,3``)."""


def join_negative_values(words: list[str]) -> list[str]:
    """``--opt -0.5,1,3`` written as ``--opt=-0.5,1,3``, which argparse would otherwise read as
    an unknown option ``-0.5,1,3``; a lone negative number (``-3``) argparse already takes."""
    joined: list[str] = []
    for word in words:
        previous = joined[-1] if joined else ""
        if (
            "," in word
            and NEGATIVE_VALUE.match(word)
            and previous.startswith("--")
            and previous != "--"
            and "=" not in previous
        ):
            joined[-1] = f"{previous}={word}"
        else:
            joined.append(word)
    return joined


# ---------------------------------------------------------------------------------------------
# Options


class _Deprecated(argparse.Action):
    """Store the value under the new option's name and say, once, that the old one is going."""

    def __init__(self, option_strings, dest, *, replacement: str, **kwargs) -> None:
        self.replacement = replacement
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print_warning(f"{option_string} is deprecated; use {self.replacement}")
        setattr(namespace, self.dest, values)


def add_deprecated_alias(p: argparse.ArgumentParser, old: str, new: str, dest: str) -> None:
    """Accept ``old`` as a hidden spelling of the option ``new`` (same ``dest``), with one
    deprecation line on stderr when it is used."""
    p.add_argument(old, dest=dest, action=_Deprecated, replacement=new, help=argparse.SUPPRESS)


def add_recognition_options(p: argparse.ArgumentParser, *, targets: bool = True) -> None:
    """--target (unless ``targets`` is False), --table, --threshold, --min-contrast."""
    group = p.add_argument_group("recognition")
    if targets:
        group.add_argument(
            "--target",
            action="append",
            metavar="NAME_OR_FILE",
            default=None,
            help="a built-in target name or a target file (repeatable); default: every "
            "built-in target",
        )
        add_added_target_option(group)
    group.add_argument(
        "--table",
        metavar="FILE",
        help="log conversion table (YAML, as 'calibrate response' writes); default: the "
        "thesis's Appendix C",
    )
    group.add_argument(
        "--threshold",
        type=int,
        default=40,
        metavar="LEVELS",
        help="differential threshold, log levels (default 40, the thesis's)",
    )
    group.add_argument(
        "--min-contrast",
        type=float,
        default=20,
        metavar="LEVELS",
        help="smallest edge contrast kept, log levels (default 20)",
    )


def table_from(args: argparse.Namespace) -> LogTable:
    """The log table of ``--table``, or the thesis's."""
    return LogTable.load(args.table) if args.table else LogTable.thesis()


def add_added_target_option(group) -> None:
    """--add-target FILE: a target looked for besides the built-in ones (or --target's)."""
    group.add_argument(
        "--add-target",
        action="append",
        metavar="NAME_OR_FILE",
        default=None,
        help="a target file (or built-in name) looked for besides the built-in targets, or "
        "besides those of --target (repeatable)",
    )


def targets_from(args: argparse.Namespace) -> list[Target]:
    """The targets of ``--target`` (every built-in one without it) and of ``--add-target``;
    two with one name refused."""
    given = list(args.target or ())
    added = list(getattr(args, "add_target", None) or ())
    if not given and not added:
        return builtin_targets()
    options = [f"--target {t}" for t in given] + [f"--add-target {t}" for t in added]
    chosen = [(option, resolve_target(t)) for option, t in zip(options, given + added)]
    if not given:
        chosen = [(f"the built-in target {t.name}", t) for t in builtin_targets()] + chosen
    return _one_per_name(chosen)


def targets_with_builtins(args: argparse.Namespace) -> list[Target]:
    """The targets of ``--target`` and ``--add-target`` and every built-in one whose name
    they do not take: what a map's marks may use (a map says which it wants)."""
    given = targets_from(args) if args.target or getattr(args, "add_target", None) else []
    names = {t.name for t in given}
    return given + [t for t in builtin_targets() if t.name not in names]


def _one_per_name(chosen: list[tuple[str, Target]]) -> list[Target]:
    """The targets of (option, target) pairs; two with one name refused, naming both."""
    given: dict[str, str] = {}
    for option, target in chosen:
        if target.name in given:
            raise InputError(
                f"{option}: target name {target.name!r} is also given by {given[target.name]}; "
                "each target needs its own name"
            )
        given[target.name] = option
    return [target for _, target in chosen]


def recognizer_from(
    args: argparse.Namespace,
    camera: Camera | None = None,
    targets: list | None = None,
    *,
    frames: int | None = None,
) -> Recognizer:
    """The Recognizer the recognition options describe (``targets``: instead of --target's);
    with a ``camera``, for its pixels' aspect (fy / fx, which turns a rolled mark's anchor);
    with the number of ``frames`` it will see, on the engine that answers them soonest
    (:func:`~vislandmark._engine.engine_for`)."""
    options = {} if camera is None else {"pixel_aspect": camera.fy / camera.fx}
    return Recognizer(
        targets if targets is not None else targets_from(args),
        table=table_from(args),
        threshold=args.threshold,
        min_contrast=args.min_contrast,
        engine=engine_for(frames),
        **options,
    )


def add_json_option(p: argparse.ArgumentParser, help: str) -> None:
    """--json: machine-readable output (see ``docs/formats.md``, *The detection JSON line*)."""
    p.add_argument("--json", action="store_true", help=help)


def add_progress_option(p: argparse.ArgumentParser) -> None:
    """--progress / --no-progress: the bar on stderr (default: when stderr is a terminal)."""
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="a progress bar on stderr: --progress always, --no-progress never (default: "
        "when stderr is a terminal)",
    )


def add_out_option(
    p: argparse.ArgumentParser,
    metavar: str,
    help: str,
    *,
    default: str | None = None,
    force: bool = True,
) -> None:
    """-o/--out: where the command's output goes; with ``force``, --force too (an output that
    exists is refused without it, :func:`check_new_output`)."""
    p.add_argument("-o", "--out", metavar=metavar, default=default, help=help)
    if force:
        add_force_option(p)


def add_force_option(p: argparse.ArgumentParser, what: str = "-o/--out") -> None:
    """--force: replace an output that exists, which is otherwise refused."""
    p.add_argument(
        "--force",
        action="store_true",
        help=f"replace {what} when it exists (without --force an existing output is refused)",
    )


def check_new_output(path: str | os.PathLike | None, force: bool, option: str = "-o/--out"):
    """Refuse an output that exists unless ``force``: the one rule of every command's -o."""
    if path is None or os.fspath(path) == "-" or force or not os.path.lexists(path):
        return
    raise InputError(f"{option} {display_name(path)}: already exists; give --force to replace it")


def add_text_out_option(p: argparse.ArgumentParser) -> None:
    """-o/--out FILE for a command that prints its results, and --force."""
    add_out_option(p, "FILE", "write what would be printed on stdout to FILE instead")


@contextlib.contextmanager
def open_output(path: str | None, force: bool = False) -> Iterator[TextIO]:
    """A text stream for ``-o/--out``: the file (created, or emptied with ``force``), or stdout
    without one."""
    if path is None or path == "-":
        yield sys.stdout
        return
    check_new_output(path, force)
    try:
        stream = open(path, "w", encoding="utf-8")  # noqa: SIM115
    except OSError as exc:
        raise InputError(
            f"-o/--out {display_name(path)}: cannot be written ({exc.strerror or exc})"
        ) from None
    with stream:
        yield stream


def make_folder(folder: Path, option: str) -> None:
    """Create an output folder, or say which option named one that cannot be made."""
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{option} {display_name(folder)}: is a file; expected a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"{option} {display_name(folder)}: cannot create the folder ({exc.strerror})"
        ) from None


def add_topic_option(p: argparse.ArgumentParser) -> None:
    """--topic T: a bag's image topic."""
    p.add_argument(
        "--topic",
        metavar="T",
        help="the image topic of a bag (default: its only sensor_msgs/Image or CompressedImage "
        "topic)",
    )


def add_max_pixels_option(p: argparse.ArgumentParser) -> None:
    """--max-pixels N: images declaring more pixels are refused before decoding."""
    p.add_argument(
        "--max-pixels",
        type=int,
        default=MAX_PIXELS,
        metavar="N",
        help=f"refuse images (files, bag messages) declaring more than N pixels, before "
        f"decoding (default {MAX_PIXELS}, 64 megapixels)",
    )


def max_pixels_from(args: argparse.Namespace) -> int:
    """The --max-pixels value, checked."""
    value = getattr(args, "max_pixels", MAX_PIXELS)
    if value < 1:
        raise InputError(f"--max-pixels must be 1 or more, got {value}")
    return value


def add_sigma_option(p: argparse.ArgumentParser) -> None:
    """--sigma DEGREES: the bearing noise (default :data:`vislandmark.pose.DEFAULT_SIGMA`)."""
    p.add_argument(
        "--sigma",
        type=float,
        default=float(np.degrees(DEFAULT_SIGMA)),
        metavar="DEGREES",
        help=f"bearing noise, degrees, 1 sigma (default {np.degrees(DEFAULT_SIGMA):g}: the "
        "spread of a still mark's bearing over frames, with the calibration's error)",
    )


def sigma_from(args: argparse.Namespace) -> float:
    """The --sigma value in radians, checked."""
    if not 0 < args.sigma <= 45:
        raise InputError(f"--sigma {args.sigma}: expected a bearing noise in (0, 45] degrees")
    return float(np.radians(args.sigma))


def add_camera_option(p: argparse.ArgumentParser) -> None:
    """--camera FILE: the camera file."""
    p.add_argument(
        "--camera",
        metavar="FILE",
        help="intrinsics YAML ('vislandmark calibrate intrinsics' writes it; see docs/formats.md, "
        "'The camera file'); default: the thesis's camera, 512 x 480 pixels, 30.8 x 23.3 "
        "degrees. Frames of another size are refused, or of the same aspect ratio rescaled",
    )


def camera_from(args: argparse.Namespace) -> Camera:
    """The camera of --camera, or the thesis's."""
    return Camera.load(args.camera) if args.camera else Camera.thesis()


def camera_for_frame(
    camera: Camera, width: int, height: int, option: str | None, said: set | None = None
) -> Camera:
    """``camera`` for frames of ``width`` x ``height`` pixels: itself, or rescaled with one
    warning line (once per size when ``said`` collects them); another aspect is refused.

    ``option`` is the camera file (``--camera``), None for the default camera."""
    source = f"--camera {display_name(option)}" if option else "the default (thesis) camera"
    fitted = camera.for_frame(width, height, source=source)
    key = (width, height)
    if fitted is not camera and (said is None or key not in said):
        print_warning(
            f"{source} is calibrated for {camera.width}x{camera.height} pixels; the frames are "
            f"{width}x{height}, the same aspect ratio: using it scaled by "
            f"{width / camera.width:g}"
        )
        if said is not None:
            said.add(key)
    return fitted


PRIOR_STD = (0.5, 10.0)
"""Standard deviations given to a --prior without its own: 0.5 m in x and y, 10° in heading."""

PRIOR_COVARIANCE = np.diag([PRIOR_STD[0] ** 2, PRIOR_STD[0] ** 2, np.radians(PRIOR_STD[1]) ** 2])
"""Covariance of a --prior without its own stds: metres², metres², radians²."""


def add_prior_option(p: argparse.ArgumentParser, help: str) -> None:
    """--prior X,Y,HEADING[,STD_XY,STD_HEADING]: a pose estimate, metres and degrees."""
    p.add_argument(
        "--prior",
        metavar="X,Y,HEADING[,STD_XY,STD_HEADING]",
        help=f"{help}; metres, metres, degrees, and optionally its standard deviations in "
        f"metres (x and y) and degrees (default {PRIOR_STD[0]:g} m, {PRIOR_STD[1]:g}°)",
    )


def prior_from(args: argparse.Namespace) -> Pose | None:
    """The --prior pose with its covariance (:data:`PRIOR_COVARIANCE` without stds), or None."""
    if not args.prior:
        return None
    expected = "expected X,Y,HEADING or X,Y,HEADING,STD_XY,STD_HEADING (m, m, degrees, m, degrees)"
    try:
        values = parse_numbers(args.prior, "--prior")
    except InputError:
        raise InputError(f"--prior {args.prior!r}: {expected}") from None
    if len(values) not in (3, 5):
        raise InputError(f"--prior {args.prior!r}: {expected}")
    x, y, heading = values[:3]
    std_xy, std_heading = values[3:] if len(values) == 5 else PRIOR_STD
    if not (std_xy > 0 and std_heading > 0):
        raise InputError(f"--prior {args.prior!r}: the standard deviations must be positive")
    cov = np.diag([std_xy**2, std_xy**2, np.radians(std_heading) ** 2])
    return Pose(x, y, float(np.radians(heading)), cov)


# ---------------------------------------------------------------------------------------------
# Values


def parse_numbers(text: str, option: str, count: int | None = None) -> list[float]:
    """Numbers separated by commas (``"1.4,2,2.8"``); ``count`` of them when given."""
    try:
        values = [float(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError:
        raise InputError(f"{option}: {text!r} must be numbers separated by commas") from None
    if not all(np.isfinite(values)):
        raise InputError(f"{option}: {text!r} must be finite numbers")
    if count is not None and len(values) != count:
        raise InputError(f"{option}: {text!r} must be {count} numbers separated by commas")
    return values


def parse_box(text: str, option: str) -> tuple[int, int, int, int]:
    """A box of pixels ``X0,Y0,X1,Y1`` (integers, half-open)."""
    try:
        x0, y0, x1, y1 = (int(v) for v in text.replace(" ", "").split(","))
    except ValueError:
        raise InputError(f"{option} {text!r}: expected four integers X0,Y0,X1,Y1") from None
    return x0, y0, x1, y1


def parse_pair(text: str, option: str, form: str = "WxH", lo: int = 1, hi: int = 8000):
    """Two integers joined by ``x`` (``"900x600"``), each from ``lo`` to ``hi``."""
    try:
        a, b = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"{option} {text!r}: expected {form}, e.g. 900x600") from None
    if not (lo <= a <= hi and lo <= b <= hi):
        raise InputError(f"{option} {text!r}: both numbers must be {lo} to {hi}")
    return a, b


def plot_size(text: str, option: str = "--plot-size") -> tuple[int, int]:
    """A figure's size ``WxH``, pixels, 100 to 8000 each."""
    return parse_pair(text, option, "WxH in pixels", 100, 8000)


def require_plotting(option: str = "--plot") -> None:
    """Refuse ``option`` before any work when matplotlib cannot be imported, with the hint."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError(f"{option} needs matplotlib: pip install 'vislandmark[plot]'") from None


def add_plot_options(p: argparse.ArgumentParser, help: str, size: str) -> None:
    """--plot FILE (``help`` says what it draws) and --plot-size WxH (default ``size``)."""
    p.add_argument(
        "--plot",
        metavar="FILE",
        help=f"{help} (needs the plot extra: pip install 'vislandmark[plot]')",
    )
    add_plot_size_option(p, size)


def add_plot_size_option(p: argparse.ArgumentParser, default: str) -> None:
    """--plot-size WxH, the figure's size in pixels."""
    p.add_argument(
        "--plot-size",
        default=default,
        metavar="WxH",
        help=f"size of the --plot figure, pixels (default {default})",
    )


# ---------------------------------------------------------------------------------------------
# Images


def recognize_each(
    names: Iterable[str], recognizer: Recognizer, failed: list[str], max_pixels: int = MAX_PIXELS
) -> Iterator[tuple[str, np.ndarray, Recognition, float]]:
    """(name, frame, result, elapsed ms) of each readable image in turn; an image that cannot
    be read or recognised (or declares more than ``max_pixels``) is reported in one line on
    stderr and added to ``failed``."""
    for name in names:
        try:
            frame = read_image(name, bits=recognizer.table.bits, max_pixels=max_pixels)
            start = time.perf_counter()
            result = recognizer.recognize(frame)
            elapsed = (time.perf_counter() - start) * 1000.0
        except (ValueError, TypeError) as exc:
            print_error(exc)
            failed.append(name)
            continue
        yield name, frame, result, elapsed
