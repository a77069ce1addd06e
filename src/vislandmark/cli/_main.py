"""The ``vislandmark`` command: recognise marks in images, list targets, run the demo."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import numpy as np

from .. import __version__
from .._imageio import ImageFileError, read_gray
from ..extraction.logtable import LogTable
from ..recognition.recognizer import Recognition, Recognizer
from ..targets import Target, builtin_targets, resolve_target, target_schema

EXIT_OK, EXIT_BAD_INPUT = 0, 2
DEMO_RUNS = 50
DEMO_SIGMA = float(np.radians(0.05))
"""Bearing noise the demo assumes, radians: 0.05°, about 0.8 px of the thesis camera."""


class InputError(Exception):
    """Bad input named by the message; the command prints it on one line and exits 2."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> None:  # noqa: D102
        sys.stderr.write(f"vislandmark: error: {message} (see 'vislandmark --help')\n")
        sys.exit(EXIT_BAD_INPUT)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 done, 2 bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_OK
    try:
        return args.run(args)
    except InputError as exc:
        sys.stderr.write(f"vislandmark: error: {exc}\n")
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # the reader of our output went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (ValueError, TypeError, OSError, ImportError) as exc:
        sys.stderr.write(f"vislandmark: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("vislandmark: interrupted\n")
        return 130


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(
        prog="vislandmark",
        description=(
            "Recognise guide marks (gray patterns, switch plates, outlets, labels) from the "
            "brightness ratios across their edges, and locate a vehicle from their bearings."
        ),
        epilog=(
            "Exit status: 0 when every input was processed, 2 for bad input. "
            "VISLANDMARK_ENGINE=numpy or numba chooses who runs the sparse stages "
            "(default: the compiled kernels when Numba is installed, pip install "
            "'vislandmark[fast]')."
        ),
    )
    parser.add_argument("--version", action="version", version=f"vislandmark {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser)
    for register in COMMANDS:
        register(sub)
    return parser


def _add_recognize(sub) -> None:
    p = sub.add_parser(
        "recognize",
        help="recognise targets in image files",
        description=(
            "Recognise targets in gray images (colour images are converted to gray). Without "
            "--target, every built-in target is searched."
        ),
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (PNG, JPEG, ...)")
    _add_target_options(p)
    p.add_argument(
        "--json", action="store_true", help="print one JSON object per image on its own line"
    )
    p.add_argument(
        "--overlay",
        metavar="DIR",
        help="also write each image with its detections drawn into DIR (NAME.overlay.png)",
    )
    p.set_defaults(run=_run_recognize)


def _add_target_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--target",
        action="append",
        metavar="NAME_OR_FILE",
        default=None,
        help="a built-in target name or a target file (repeatable)",
    )
    p.add_argument(
        "--table",
        metavar="FILE",
        help="log conversion table (YAML); default: the thesis's Appendix C",
    )
    p.add_argument(
        "--threshold",
        type=int,
        default=40,
        help="differential threshold, log levels (default 40, the thesis's)",
    )
    p.add_argument(
        "--min-contrast",
        type=float,
        default=20,
        help="smallest edge contrast kept, log levels (default 20)",
    )


def _recognizer_from(args) -> Recognizer:
    targets: list[Target] = (
        [resolve_target(t) for t in args.target] if args.target else builtin_targets()
    )
    given: dict[str, str] = {}
    for option, target in zip(args.target or (), targets):
        if target.name in given:
            raise InputError(
                f"--target {option}: target name {target.name!r} is also given by "
                f"--target {given[target.name]}; each target needs its own name"
            )
        given[target.name] = option
    table = LogTable.load(args.table) if args.table else LogTable.thesis()
    return Recognizer(
        targets, table=table, threshold=args.threshold, min_contrast=args.min_contrast
    )


def read_image(path: str | Path, table: LogTable) -> np.ndarray:
    """Read an image file as a gray frame suited to ``table`` (uint8, or uint16 for 10-bit).

    Raises
    ------
    InputError
        The file is missing, a directory, unreadable or corrupt, or its depth does not suit the
        table.
    """
    try:
        return read_gray(path, table.bits)
    except ImageFileError as exc:
        raise InputError(str(exc)) from None


def _recognize_each(names, recognizer: Recognizer, failed: list[str]):
    """(name, frame, result, elapsed ms) of each readable image in turn; an image that cannot
    be read or recognised is reported on stderr in one line and added to ``failed``."""
    for name in names:
        try:
            frame = read_image(name, recognizer.table)
            start = time.perf_counter()
            result = recognizer.recognize(frame)
            elapsed = (time.perf_counter() - start) * 1000.0
        except (InputError, ValueError, TypeError) as exc:
            sys.stderr.write(f"vislandmark: error: {exc}\n")
            failed.append(name)
            continue
        yield name, frame, result, elapsed


def _run_recognize(args) -> int:
    recognizer = _recognizer_from(args)
    failed: list[str] = []
    for name, frame, result, elapsed in _recognize_each(args.images, recognizer, failed):
        if args.json:
            print(json.dumps(recognition_json(name, result, elapsed)), flush=True)
        else:
            print(format_recognition(name, result, elapsed), flush=True)
        if args.overlay:
            _write_overlay(Path(args.overlay), name, frame, result)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def _make_folder(folder: Path, option: str) -> None:
    """Create an output folder, or say which option named one that cannot be made."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{option} {folder}: cannot create the folder ({exc.strerror})") from None


def _write_overlay(folder: Path, image: str, frame: np.ndarray, result: Recognition) -> None:
    from ..viz import draw_detections

    _make_folder(folder, "--overlay")
    out = folder / (Path(image).stem + ".overlay.png")
    if not cv2.imwrite(str(out), draw_detections(frame, result)):
        raise InputError(f"{out}: cannot be written")


def recognition_json(image: str, result: Recognition, elapsed_ms: float) -> dict:
    """The JSON object of one image, as DESIGN.md specifies."""
    return result.to_json(image, elapsed_ms)


def format_recognition(image: str, result: Recognition, elapsed_ms: float) -> str:
    """A readable table of one image's detections."""
    height, width = result.shape
    lines = [
        f"{image}  ({width} x {height}, {elapsed_ms:.2f} ms, "
        f"{len(result.detections)} detection{'s' * (len(result.detections) != 1)})"
    ]
    if result.dark_fraction > 0.01:
        lines.append(
            f"  note: {100 * result.dark_fraction:.0f}% of the frame is under the "
            "table's floor (too dark to measure)"
        )
    if result.detections:
        lines.append(
            f"  {'target':<20} {'u':>8} {'v':>8}   {'box (x0, y0, x1, y1)':<28} {'lines h/v':>9}"
        )
    for d in result.detections:
        box = ", ".join(f"{v:.1f}" for v in d.box)
        lines.append(
            f"  {d.target:<20} {d.center[0]:8.2f} {d.center[1]:8.2f}   {box:<28} "
            f"{d.lines['horizontal']:>4}/{d.lines['vertical']:<4}"
        )
    return "\n".join(lines)


def _add_targets(sub) -> None:
    p = sub.add_parser(
        "targets",
        help="list the built-in targets, show one, or print the file format",
        description="List the built-in targets, show one in detail, or print the file format.",
    )
    p.add_argument(
        "--schema", action="store_true", help="print the JSON Schema of the target file format"
    )
    p.add_argument(
        "--show",
        metavar="NAME_OR_FILE",
        help="show one target as the thesis's processing dialogue does (Fig. 5.2, "
        "5.5): every edge's side, distance or ratio, direction, contrast, level",
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="with --show, draw the ideal profile with its tolerances to a PNG "
        "(needs the plot extra: pip install 'vislandmark[plot]')",
    )
    p.set_defaults(run=_run_targets)


def _run_targets(args) -> int:
    if args.schema:
        print(json.dumps(target_schema(), indent=2, ensure_ascii=False))
        return EXIT_OK
    if args.plot and not args.show:
        raise InputError("--plot goes with --show NAME")
    if args.show:
        from ..viz import format_target, plot_target

        target = resolve_target(args.show)
        print(format_target(target))
        if args.plot:
            plot_target(target, args.plot)
            print(f"wrote {args.plot}")
        return EXIT_OK
    for t in builtin_targets():
        edges = "+".join(str(len(i.edges)) for i in t.horizontal)
        vertical = "+".join(str(len(i.edges)) for i in t.vertical) or "-"
        print(f"{t.name:<20} edges h {edges:<5} v {vertical:<5} {t.description}")
    return EXIT_OK


def _add_demo(sub) -> None:
    from ..synth import scene_names

    p = sub.add_parser(
        "demo",
        help="simulated lab scene end to end: recognise, compare with the truth, locate",
        description=(
            "Render a simulated scene of the thesis's lab (no camera needed), recognise every "
            "built-in target, print the detections beside the ground truth and, where three or "
            "more mapped marks are recognised, the vehicle pose beside the true one. Writes the "
            "frame, an overlay of the detections and a line-analysis figure into --out."
        ),
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default="demo-out",
        help="folder for frame.png, overlay.png, line.png (default ./demo-out)",
    )
    p.add_argument(
        "--scene",
        default="lab",
        choices=scene_names(),
        metavar="NAME",
        help="scene to render: " + ", ".join(scene_names()) + " (default lab)",
    )
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.set_defaults(run=_run_demo)


def _run_demo(args) -> int:
    from .. import synth, viz
    from ..pose._localize import Mark, MarkMap, locate

    recognizer = Recognizer(builtin_targets())
    out = Path(args.out)
    _make_folder(out, "--out")
    scene, view, _ = synth.lab_scene(args.scene)
    frame = synth.render_lab(args.scene, seed=args.seed)
    result = recognizer.recognize(frame.image)
    times = []
    for _ in range(DEMO_RUNS):
        start = time.perf_counter()
        recognizer.recognize(frame.image)
        times.append((time.perf_counter() - start) * 1000.0)
    elapsed = float(np.median(times))
    camera = view.camera

    print(
        f"scene {args.scene!r}: {frame.image.shape[1]} x {frame.image.shape[0]}, "
        f"{len(frame.truth)} marks in view, all {len(recognizer.targets)} built-in targets "
        f"recognised in {elapsed:.2f} ms (median of {DEMO_RUNS} runs)"
    )
    truths = [(f.target, f.center, t) for t in frame.truth for f in t.features]
    print(
        f"  {'target':<18} {'u':>7} {'v':>7} {'true u':>7} {'true v':>7} {'error px':>8} "
        f"{'dist m':>6} {'bearing°':>8} {'true°':>7}"
    )
    for det in result.detections:
        match = min(
            (t for t in truths if t[0] == det.target),
            key=lambda t: np.hypot(t[1][0] - det.center[0], t[1][1] - det.center[1]),
            default=None,
        )
        bearing = np.degrees(camera.bearing(*det.center))
        if match is None:
            print(
                f"  {det.target:<18} {det.center[0]:7.1f} {det.center[1]:7.1f} "
                f"{'-':>7} {'-':>7} {'-':>8} {'-':>6} {bearing:8.2f} {'-':>7}  (no such mark)"
            )
            continue
        _, (tu, tv), mark = match
        error = float(np.hypot(tu - det.center[0], tv - det.center[1]))
        print(
            f"  {det.target:<18} {det.center[0]:7.1f} {det.center[1]:7.1f} {tu:7.1f} {tv:7.1f} "
            f"{error:8.2f} {mark.distance:6.2f} {bearing:8.2f} "
            f"{np.degrees(mark.bearing):7.2f}"
        )
    missed = sorted({t[0] for t in truths} - {d.target for d in result.detections})
    if missed:
        print(f"  not recognised: {', '.join(missed)}")

    marks = MarkMap(
        tuple(
            Mark(m.id, m.target, m.x, m.y, m.height, m.facing)
            for m in scene.map_marks()
            if m.target
        )
    )
    location = locate(result.detections, camera, marks, sigma=DEMO_SIGMA)
    if location.pose is not None:
        pose = location.pose
        sx, sy, sh = pose.std
        print(
            f"pose from {len(location.used)} marks: x {pose.x:.3f} m, y {pose.y:.3f} m, "
            f"heading {np.degrees(pose.heading):.2f}° (std {100 * sx:.1f} cm, "
            f"{100 * sy:.1f} cm, {np.degrees(sh):.2f}°)"
        )
        print(
            f"true pose:          x {view.x:.3f} m, y {view.y:.3f} m, "
            f"heading {np.degrees(view.heading):.2f}°"
        )
    else:
        print(f"no pose: {location.message}")

    _write_map(out / "map.yaml", marks, f"marks of the simulated scene {args.scene!r}")
    cv2.imwrite(str(out / "frame.png"), frame.image)
    overlay = viz.draw_detections(frame.image, result, truth=[(t[0], t[1]) for t in truths])
    cv2.imwrite(str(out / "overlay.png"), overlay)
    row = (
        int(round(result.detections[0].center[1]))
        if result.detections
        else frame.image.shape[0] // 2
    )
    analysis = viz.analyse_line(frame.image, row)
    cv2.imwrite(str(out / "line.png"), viz.line_analysis_image(analysis))
    print(
        f"wrote {out / 'frame.png'}, {out / 'overlay.png'}, {out / 'line.png'} (row {row}) "
        f"and {out / 'map.yaml'}"
    )
    return EXIT_OK


def _write_map(path: Path, marks, description: str) -> None:
    """Write a map that ``MarkMap.load`` reads (facing in degrees)."""
    lines = [f"description: {json.dumps(description)}", "marks:"]
    for m in marks:
        entry = f"  - {{id: {json.dumps(m.id)}, target: {m.target}, x: {m.x:.4f}, y: {m.y:.4f}"
        if m.height is not None:
            entry += f", height: {m.height:.4f}"
        if m.facing is not None:
            entry += f", facing: {np.degrees(m.facing):.3f}"
        lines.append(entry + "}")
    path.write_text("\n".join(lines) + "\n")


def _add_locate(sub) -> None:
    p = sub.add_parser(
        "locate",
        help="vehicle pose from the marks recognised in images and a map",
        description=(
            "Recognise the marks in each image, associate them with the map's marks and solve "
            "for the vehicle's position and heading (thesis App. A): three or more marks by least "
            "squares from the closed-form start; with --prior, one or two marks refine it."
        ),
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files")
    p.add_argument(
        "--map",
        required=True,
        metavar="FILE",
        help="YAML map: marks: [{id, target, x, y, height?, facing? (degrees)}]",
    )
    p.add_argument(
        "--camera",
        metavar="FILE",
        help="intrinsics YAML (vislandmark calibrate intrinsics); default: the "
        "thesis's camera, 512 x 480, 30.8 x 23.3 degrees",
    )
    p.add_argument(
        "--prior",
        metavar="X,Y,HEADING",
        help="pose estimate: metres, metres, degrees (enables association by "
        "predicted bearing and one- or two-mark updates)",
    )
    p.add_argument(
        "--sigma", type=float, default=0.5, help="bearing noise, degrees, 1 sigma (default 0.5)"
    )
    _add_target_options(p)
    p.add_argument("--json", action="store_true", help="one JSON object per image")
    p.set_defaults(run=_run_locate)


def _run_locate(args) -> int:
    from ..pose._localize import MarkMap, Pose, locate
    from ..pose.camera import Camera

    mark_map = MarkMap.load(args.map)
    camera = Camera.load(args.camera) if args.camera else Camera.thesis()
    prior = None
    if args.prior:
        try:
            x, y, heading = (float(v) for v in args.prior.split(","))
        except ValueError:
            raise InputError(
                f"--prior {args.prior!r}: expected X,Y,HEADING (m, m, degrees)"
            ) from None
        prior = Pose(x, y, np.radians(heading), np.diag([0.25, 0.25, np.radians(10.0) ** 2]))
    if not 0 < args.sigma <= 45:
        raise InputError(f"--sigma {args.sigma}: expected a bearing noise in (0, 45] degrees")
    recognizer = _recognizer_from(args)
    failed: list[str] = []
    for name, _, result, _ in _recognize_each(args.images, recognizer, failed):
        location = locate(
            result.detections, camera, mark_map, prior=prior, sigma=np.radians(args.sigma)
        )
        if args.json:
            print(json.dumps(location_json(name, result, location)), flush=True)
        else:
            print(format_location(name, result, location), flush=True)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def location_json(image: str, result: Recognition, location) -> dict:
    """One image's pose and the use made of each detection, as a JSON object."""
    pose = location.pose
    out: dict = {
        "image": str(image),
        "pose": None,
        "method": location.method,
        "message": location.message,
    }
    if pose is not None:
        sx, sy, sh = pose.std
        out["pose"] = {
            "x": round(pose.x, 4),
            "y": round(pose.y, 4),
            "heading_deg": round(float(np.degrees(pose.heading)), 3),
            "std": {
                "x": round(sx, 4),
                "y": round(sy, 4),
                "heading_deg": round(float(np.degrees(sh)), 3),
            },
        }
    out["detections"] = [
        {
            **d.to_json(),
            "bearing_deg": round(float(np.degrees(b)), 3),
            "mark": m.id if m is not None else None,
            "status": st,
            "reason": why,
        }
        for d, b, m, st, why in zip(
            result.detections, location.bearings, location.marks, location.status, location.reasons
        )
    ]
    return out


def format_location(image: str, result: Recognition, location) -> str:
    """A readable account of one image's pose."""
    lines = [f"{image}: {len(result.detections)} detections"]
    for d, b, m, st, why in zip(
        result.detections, location.bearings, location.marks, location.status, location.reasons
    ):
        mark = m.id if m is not None else "-"
        lines.append(
            f"  {d.target:<20} bearing {np.degrees(b):8.2f}°  mark {mark:<10} {st}"
            + (f" ({why})" if why else "")
        )
    pose = location.pose
    if pose is None:
        lines.append(f"  no pose: {location.message}")
    else:
        sx, sy, sh = pose.std
        lines.append(
            f"  pose x {pose.x:.3f} ± {sx:.3f} m, y {pose.y:.3f} ± {sy:.3f} m, heading "
            f"{np.degrees(pose.heading):.2f} ± {np.degrees(sh):.2f}° ({location.method})"
        )
    return "\n".join(lines)


def _add_inspect(sub) -> None:
    p = sub.add_parser(
        "inspect",
        help="one line's analysis: its edges as a table, and thesis Fig. 6.1 as a plot",
        description=(
            "Take one row (or column) of an image through the log table and the edge stages and "
            "print its edges (position, direction, high, low, contrast, level) as thesis "
            "Fig. 5.3 (d) lists them; with --plot, draw Fig. 6.1's three panels: the log gray "
            "profile, the differential profile with the threshold, the log difference of edges."
        ),
    )
    p.add_argument("image", metavar="IMAGE")
    line = p.add_mutually_exclusive_group(required=True)
    line.add_argument("--row", type=int, metavar="N", help="the row to analyse")
    line.add_argument("--col", type=int, metavar="N", help="the column to analyse")
    p.add_argument(
        "--from",
        dest="start",
        type=int,
        metavar="X0",
        default=None,
        help="first pixel along the line to list and plot",
    )
    p.add_argument(
        "--to",
        dest="stop",
        type=int,
        metavar="X1",
        default=None,
        help="last pixel along the line to list and plot (exclusive)",
    )
    p.add_argument("--plot", metavar="FILE", help="write Fig. 6.1 to this PNG (plot extra)")
    p.add_argument(
        "--size", default="900x600", metavar="WxH", help="plot size in pixels (default 900x600)"
    )
    p.add_argument("--table", metavar="FILE", help="log conversion table (YAML)")
    p.add_argument("--threshold", type=int, default=40, help="differential threshold (40)")
    p.add_argument("--min-contrast", type=float, default=20, help="contrast threshold (20)")
    p.set_defaults(run=_run_inspect)


def _run_inspect(args) -> int:
    from ..viz import analyse_line, format_line, save_line_plot

    table = LogTable.load(args.table) if args.table else LogTable.thesis()
    frame = read_image(args.image, table)
    axis, index = ("rows", args.row) if args.row is not None else ("cols", args.col)
    analysis = analyse_line(
        frame,
        index,
        axis=axis,
        table=table,
        threshold=args.threshold,
        min_contrast=args.min_contrast,
    )
    span = _span(args.start, args.stop, analysis.profile.shape[0])
    print(format_line(analysis, span))
    if args.plot:
        save_line_plot(analysis, args.plot, _size(args.size), span)
        print(f"wrote {args.plot}")
    return EXIT_OK


def _span(start, stop, length: int) -> tuple[int, int]:
    start = 0 if start is None else start
    stop = length if stop is None else stop
    if not 0 <= start < stop <= length:
        raise InputError(f"--from {start} --to {stop}: expected 0 <= X0 < X1 <= {length}")
    return start, stop


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: expected WxH in pixels, e.g. 900x600") from None
    if not (100 <= width <= 8000 and 100 <= height <= 8000):
        raise InputError(f"--size {text!r}: width and height must be 100 to 8000 pixels")
    return width, height


def _add_teach(sub) -> None:
    p = sub.add_parser(
        "teach",
        help="derive a target file from an example image of the mark",
        description=(
            "Draw a box around a mark in an example image; the edge sequence that repeats across "
            "its rows (and columns, for the vertical identifier) becomes a target: the strongest "
            "edge is the primary one, and the distance, ratio, contrast and level allowances "
            "come from the spread across the lines plus margins for scale and light. Prints how "
            "the new target does on the example, and on it scaled and dimmed."
        ),
    )
    p.add_argument("image", metavar="IMAGE")
    p.add_argument(
        "--box",
        required=True,
        metavar="X0,Y0,X1,Y1",
        help="pixels around the mark (half-open), at least 9 x 9",
    )
    p.add_argument("--name", required=True, help="the new target's name")
    p.add_argument(
        "-o", "--out", metavar="FILE", help="write the target file here (default NAME.yaml)"
    )
    p.add_argument(
        "--alternative",
        metavar="FILE",
        help="add the taught identifier as an alternative to this target file "
        "(written back, or to --out)",
    )
    p.add_argument("--table", metavar="FILE", help="log conversion table (YAML)")
    p.add_argument("--threshold", type=int, default=40, help="differential threshold (40)")
    p.add_argument("--min-contrast", type=float, default=20, help="contrast threshold (20)")
    p.set_defaults(run=_run_teach)


def _run_teach(args) -> int:
    import dataclasses

    from ..targets import load_target
    from ..teach import dim_frame, scaled_frame, target_yaml, teach_target

    table = LogTable.load(args.table) if args.table else LogTable.thesis()
    frame = read_image(args.image, table)
    try:
        box = tuple(int(v) for v in args.box.split(","))
    except ValueError:
        raise InputError(f"--box {args.box!r}: expected four integers X0,Y0,X1,Y1") from None
    taught = teach_target(
        frame, box, args.name, table=table, threshold=args.threshold, min_contrast=args.min_contrast
    )
    if args.alternative:
        base = load_target(args.alternative)
        taught = dataclasses.replace(base, horizontal=base.horizontal + taught.horizontal)
        out = Path(args.out or args.alternative)
    else:
        out = Path(args.out or f"{args.name}.yaml")
    text = target_yaml(taught)
    from ..targets import parse_target

    parse_target(yaml_load(text), source=str(out))
    out.write_text(text)
    print(
        f"wrote {out}: {len(taught.horizontal)} horizontal identifier(s) of "
        + "+".join(str(len(i.edges)) for i in taught.horizontal)
        + " edges, "
        + (
            f"vertical of {len(taught.vertical[0].edges)} edges"
            if taught.vertical
            else "no vertical identifier"
        )
    )
    recognizer = Recognizer(
        [taught], table=table, threshold=args.threshold, min_contrast=args.min_contrast
    )
    trials = [("the example", frame)]
    trials += [(f"scaled x{s:g}", scaled_frame(frame, s)) for s in (0.5, 0.75, 1.5)]
    trials += [(f"light x{k:g}", dim_frame(frame, table, k)) for k in (0.5, 0.3)]
    for label, image in trials:
        dets = recognizer.recognize(image).detections
        where = (
            ", ".join(
                f"({d.center[0]:.1f}, {d.center[1]:.1f}) {d.lines['horizontal']}/"
                f"{d.lines['vertical']} lines"
                for d in dets
            )
            or "not found"
        )
        print(f"  {label:<14} {where}")
    return EXIT_OK


def yaml_load(text: str):
    """Parse YAML text safely."""
    import yaml

    return yaml.safe_load(text)


def _add_calibrate(sub) -> None:
    p = sub.add_parser(
        "calibrate",
        help="measure the camera response (log table) or the lens intrinsics",
        description=(
            "Calibrate the image acquisition system. 'response' measures how the grabber's "
            "readings follow the light (thesis §6.3) and writes the log conversion table that "
            "'recognize --table' reads; 'intrinsics' measures focal lengths, principal point "
            "and lens distortion from chessboard photographs and writes a camera file."
        ),
        epilog="Run 'vislandmark calibrate COMMAND --help' for each one's options.",
    )
    p.set_defaults(run=_run_calibrate_help, calibrate_parser=p)
    steps = p.add_subparsers(title="calibrations", metavar="COMMAND", parser_class=_Parser)

    r = steps.add_parser(
        "response",
        help="camera response -> log conversion table (thesis §6.3, §4.1)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Measure the camera response and build the log conversion table, C = A log10(O) + B\n"
            "(thesis eq. 4-3): the brightest row gives 255, the dimmest row (reading 10) the\n"
            "floor 10; readings under the floor are left unchanged.\n\n"
            "From images (§6.3): photograph one scene from one place, the brightest area to be\n"
            "measured approaching 255 at the widest aperture, then close the lens half a stop\n"
            "(or a stop) at a time until the readings reach zero; give the aperture index of\n"
            "each image in the same order. The light is taken as proportional to 1/index^2\n"
            "(eq. 4-2). A few constant-brightness areas (--area, or found automatically) are\n"
            "averaged in each image; their curves are slid onto one another where their\n"
            "readings overlap and checked for agreement, smoothness and monotony.\n\n"
            "From a written table (--table): a CSV with the columns aperture_index and\n"
            "brightness_reading (optionally object_brightness), '#' comment lines, such as\n"
            "Table 4.1 of the thesis."
        ),
        epilog=(
            "examples:\n"
            "  vislandmark calibrate response f*.png --apertures 1.4,1.7,2,2.4,2.8,3.4,4,4.7,"
            "5.6,6.4,8,9.5 --out camera.yaml\n"
            "  vislandmark calibrate response --table table_4_1.csv --out thesis.yaml\n\n"
            "Exit status: 0 when the table was made (warnings are printed), 2 for bad input\n"
            "(an unreadable image, a saturated or empty area, a curve that is not monotone)."
        ),
    )
    r.add_argument(
        "images",
        nargs="*",
        metavar="IMAGE",
        help="the series of one scene, one image per aperture (8-bit, or 16-bit holding 10-bit)",
    )
    r.add_argument(
        "--apertures",
        metavar="LIST",
        help="aperture index of each image, comma-separated, e.g. 1.4,1.7,2,2.4 (light ∝ 1/index²)",
    )
    r.add_argument(
        "--area",
        action="append",
        metavar="X0,Y0,X1,Y1",
        help=(
            "a constant-brightness area, pixels, half-open (repeatable); default: up to 4 flat "
            "areas of different brightness found in the brightest image"
        ),
    )
    r.add_argument(
        "--table",
        metavar="CSV",
        help="build the table from a written reading table instead of images",
    )
    r.add_argument(
        "--brightness",
        choices=("half-stops", "aperture", "column"),
        default="half-stops",
        help=(
            "with --table, the light of each row: half-stops = 255*2^(-k/2) for the k-th half "
            "stop (default; gives the thesis's A = 148.0, B = -101.1), aperture = 1/index^2 of "
            "the marked index, column = the object_brightness column as written"
        ),
    )
    r.add_argument(
        "--bits",
        type=int,
        choices=(8, 10),
        default=None,
        help="grabber depth: 8 (256 entries) or 10 (1024 entries); default from the input",
    )
    r.add_argument(
        "--step",
        type=float,
        default=0.5,
        help="spacing of the table's rows, stops (default 0.5, half stops as Table 4.1)",
    )
    r.add_argument(
        "--tolerance",
        type=float,
        default=3.0,
        help="warn when the areas disagree by more than this many log levels (default 3)",
    )
    r.add_argument(
        "--debevec",
        action="store_true",
        help=(
            "also recover the response with OpenCV's Debevec method and print the difference "
            "in log levels (it needs a scene with a wide spread of brightness, such as a wall "
            "lit unevenly; a few flat patches leave it underdetermined)"
        ),
    )
    r.add_argument("--name", default="", help="name written into the table file")
    r.add_argument(
        "--out",
        metavar="FILE",
        help="write the table here (YAML, for 'recognize --table'); without it nothing is written",
    )
    r.set_defaults(run=_run_calibrate_response)

    i = steps.add_parser(
        "intrinsics",
        help="focal lengths, principal point and distortion from chessboard photographs",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Calibrate the lens from photographs of a flat printed chessboard in different\n"
            "poses (tilted, near the corners of the view), all of one size: corners found by\n"
            "OpenCV (findChessboardCorners, cornerSubPix), then calibrateCamera. Images where\n"
            "the board is not found are listed and left out; at least 3 must remain. Prints the\n"
            "intrinsics, the RMS reprojection error and each image's error, and writes a camera\n"
            "file (fx, fy, cx, cy, distortion k1 k2 p1 p2 k3, size, rms) for the bearings."
        ),
        epilog=(
            "example:\n"
            "  vislandmark calibrate intrinsics left*.jpg --board 9x6 --square 0.025 "
            "--out camera.yaml\n\n"
            "Exit status: 0 when the camera was calibrated, 2 for bad input (an unreadable\n"
            "image, images of different sizes, the board found in fewer than 3 images)."
        ),
    )
    i.add_argument("images", nargs="+", metavar="IMAGE", help="chessboard photographs")
    i.add_argument(
        "--board",
        default="9x6",
        metavar="COLSxROWS",
        help="inner corners along the board's two sides (default 9x6, a board of 10 x 7 squares)",
    )
    i.add_argument(
        "--square",
        type=float,
        default=0.025,
        help="side of one square, metres (default 0.025); sets only the unit of the poses",
    )
    i.add_argument(
        "--fix-k3",
        action="store_true",
        help="hold the third radial distortion coefficient at 0 (narrow lenses, few images)",
    )
    i.add_argument("--name", default="", help="name written into the camera file")
    i.add_argument(
        "--out",
        metavar="FILE",
        help="write the camera here (YAML); without it nothing is written",
    )
    i.set_defaults(run=_run_calibrate_intrinsics)


def _run_calibrate_help(args) -> int:
    args.calibrate_parser.print_help()
    return EXIT_OK


def _parse_numbers(text: str, option: str, count: int | None = None) -> list[float]:
    try:
        values = [float(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError:
        raise ValueError(f"{option}: {text!r} must be numbers separated by commas") from None
    if count is not None and len(values) != count:
        raise ValueError(f"{option}: {text!r} must be {count} numbers separated by commas")
    return values


def _run_calibrate_response(args) -> int:
    from ..calibration._calibrate import (
        compare_with_debevec,
        load_images,
        response_from_series,
        response_from_table,
    )

    if args.table:
        if args.images or args.apertures or args.area or args.debevec:
            raise ValueError(
                "--table: give either IMAGE files with --apertures, or --table, not both"
            )
        result = response_from_table(
            args.table, brightness=args.brightness, bits=args.bits, name=args.name
        )
        source = args.table
    else:
        if not args.images:
            raise ValueError("IMAGE: give the series of images with --apertures, or --table CSV")
        if not args.apertures:
            raise ValueError("--apertures: give the aperture index of each image, e.g. 1.4,2,2.8")
        apertures = _parse_numbers(args.apertures, "--apertures")
        if len(apertures) != len(args.images):
            raise ValueError(f"--apertures: {len(apertures)} values for {len(args.images)} images")
        areas = (
            [tuple(int(v) for v in _parse_numbers(a, "--area", 4)) for a in args.area]
            if args.area
            else None
        )
        images = load_images(args.images, bits=args.bits)
        bits = args.bits or (8 if images[0].dtype == np.uint8 else 10)
        result = response_from_series(
            images,
            apertures,
            areas,
            bits=bits,
            step=args.step,
            tolerance=args.tolerance,
            names=args.images,
            name=args.name,
        )
        source = f"{len(images)} images"
    a, b = result.table.coefficients
    print(
        f"response from {source}: {result.light.size} rows, {result.table.bits}-bit table, "
        f"C = {a:.2f} log10(O) {'+' if b >= 0 else '-'} {abs(b):.2f}"
    )
    for n, area in enumerate(result.areas):
        print(
            f"  area {n} {area.area}: {area.offset:+.2f} stops, readings "
            f"{area.readings.min():.1f}..{area.readings.max():.1f} in {len(area.images)} images"
        )
    print(f"  {'light O':>8} {'reading':>8} {'level C':>8} {'spread':>7}")
    levels = a * np.log10(result.light) + b
    for o, reading, c, s in zip(result.light, result.readings, levels, result.spread_levels):
        print(f"  {o:8.2f} {reading:8.1f} {c:8.1f} {s:7.2f}")
    if result.areas:
        print(f"  areas agree within {result.disagreement_levels:.2f} log levels")
    for w in result.warnings:
        print(f"  warning: {w}")
    if args.debevec:
        cmp = compare_with_debevec(images, apertures, result)
        print(
            f"  Debevec (OpenCV) over readings {cmp.readings[0]}..{cmp.readings[-1]}: differs "
            f"by at most {cmp.max_difference:.2f} log levels "
            f"(rms {float(np.sqrt(np.mean(cmp.difference_levels**2))):.2f})"
        )
    if args.out:
        result.save(args.out)
        print(f"wrote {args.out}")
    return EXIT_OK


def _run_calibrate_intrinsics(args) -> int:
    from ..calibration._calibrate import calibrate_intrinsics, load_images

    try:
        cols, rows = (int(v) for v in args.board.lower().split("x"))
    except ValueError:
        raise ValueError(f"--board: {args.board!r} must be COLSxROWS, e.g. 9x6") from None
    images = load_images(args.images)
    result = calibrate_intrinsics(
        images,
        (cols, rows),
        args.square,
        names=args.images,
        fix_k3=args.fix_k3,
        name=args.name,
    )
    cam = result.camera
    hfov, vfov = (np.degrees(v) for v in cam.fov)
    print(
        f"camera from {len(result.used)} of {len(args.images)} images: {cam.width} x "
        f"{cam.height}, fx {cam.fx:.2f} fy {cam.fy:.2f} px, cx {cam.cx:.2f} cy {cam.cy:.2f}, "
        f"field of view {hfov:.2f} x {vfov:.2f} deg"
    )
    print("  distortion (k1 k2 p1 p2 k3): " + " ".join(f"{d:.5f}" for d in cam.distortion))
    print(f"  RMS reprojection error {result.rms:.3f} px")
    for nm, err in result.errors.items():
        print(f"  {err:7.3f} px  {nm}")
    for nm in result.rejected:
        print(f"  warning: board not found in {nm}; left out")
    if args.out:
        result.save(args.out)
        print(f"wrote {args.out}")
    return EXIT_OK


def _add_watch(sub) -> None:
    p = sub.add_parser(
        "watch",
        help="recognise targets in a live camera, a video file or a folder of images",
        description=(
            "Recognise targets frame by frame in a V4L2 camera (an index or /dev/videoN), a "
            "video file, or a folder or glob pattern of images (natural order). Camera frames "
            "are converted to gray and centre-cropped, then resized, to the frame-buffer size. "
            "Prints the detections of each frame, then a summary (frames, detections per "
            "target, frames/s, frames that could not be read). Ctrl-C stops with the summary."
        ),
        epilog="Exit status: 0 when every frame was read, 2 for bad input or unreadable frames.",
    )
    p.add_argument(
        "source",
        metavar="SOURCE",
        help="camera index or /dev/videoN, a video file, a folder or a glob pattern of images",
    )
    _add_target_options(p)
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
    p.add_argument(
        "--json",
        action="store_true",
        help="one JSON object per recognised frame (recognize --json's, with frame and "
        "timestamp); the summary goes to stderr",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="progress bar on stderr for files (default: only when stdout is redirected and "
        "stderr is a terminal)",
    )
    p.set_defaults(run=_run_watch)


def _run_watch(args) -> int:
    from ..sources._capture import open_source, parse_size, watch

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
    recognizer = _recognizer_from(args)
    source = open_source(
        args.source,
        size,
        recognizer.table.bits,
        retries=args.retries,
        reconnect=not args.no_reconnect,
    )

    def on_result(frame, result, elapsed_ms) -> None:
        if args.json:
            record = {"frame": frame.index, "timestamp": round(frame.timestamp, 4)}
            record.update(recognition_json(frame.name, result, elapsed_ms))
            print(json.dumps(record), flush=True)
        elif result.detections:
            found = ", ".join(
                f"{d.target} ({d.center[0]:.1f}, {d.center[1]:.1f})" for d in result.detections
            )
            print(f"frame {frame.index} ({frame.timestamp:.3f} s): {found}", flush=True)

    progress = True if args.progress else (None if not sys.stdout.isatty() else False)
    summary = watch(
        source,
        recognizer,
        every=args.every,
        max_frames=args.max_frames,
        on_result=on_result,
        progress=progress,
    )
    if args.json:
        sys.stderr.write(summary.format() + "\n")
    else:
        print(summary.format(), flush=True)
    if summary.interrupted:
        return 130
    if summary.error:
        sys.stderr.write(f"vislandmark: error: {summary.error}\n")
        return EXIT_BAD_INPUT
    if summary.dropped:
        first = summary.dropped[0]
        sys.stderr.write(
            f"vislandmark: error: {summary.corrupt} frames could not be read; frame "
            f"{first.index}: {first.reason}\n"
        )
        return EXIT_BAD_INPUT
    return EXIT_OK


def _add_batch(sub) -> None:
    p = sub.add_parser(
        "batch",
        help="recognise every image of a folder on all cores into a JSON-lines file",
        description=(
            "Recognise every image of a folder or glob pattern (natural order) on all cores, "
            "or on a Dask cluster, writing one line per image to --output in input order: "
            'recognize --json\'s object, or {"image": PATH, "error": MESSAGE} for an image '
            "that cannot be read. Resumable: a rerun skips the images already in the output "
            "and repairs a last line cut short by an interruption."
        ),
        epilog="Exit status: 0 when every image was processed, 2 for bad input or unreadable "
        "images, 130 when interrupted (run again to resume).",
    )
    p.add_argument("inputs", metavar="FOLDER_OR_GLOB", help="a folder or a glob pattern of images")
    p.add_argument(
        "-o", "--output", required=True, metavar="FILE", help="the JSON-lines file to write"
    )
    _add_target_options(p)
    p.add_argument(
        "--workers", type=int, default=None, metavar="N", help="processes (default: every core)"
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
    p.add_argument(
        "--progress",
        action="store_true",
        help="progress bar on stderr (default: when stderr is a terminal)",
    )
    p.set_defaults(run=_run_batch)


def _run_batch(args) -> int:
    from ..batch import RecognizerSpec, run_batch

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be 1 or more, got {args.workers}")
    spec = RecognizerSpec(tuple(args.target or ()), args.table, args.threshold, args.min_contrast)
    try:
        summary = run_batch(
            args.inputs,
            spec,
            args.output,
            workers=args.workers,
            resume=not args.no_resume,
            progress=True if args.progress else None,
            dask=args.dask,
        )
    except ImportError as exc:
        raise InputError(str(exc)) from None
    print(summary.format(), flush=True)
    if summary.interrupted:
        return 130
    if summary.errors:
        sys.stderr.write(
            f"vislandmark: error: {len(summary.errors)} of {summary.images} images could not "
            f"be processed; their lines in {summary.output} say why\n"
        )
        return EXIT_BAD_INPUT
    return EXIT_OK


COMMANDS: list[Callable] = [
    _add_demo,
    _add_recognize,
    _add_locate,
    _add_targets,
    _add_inspect,
    _add_teach,
    _add_calibrate,
    _add_watch,
    _add_batch,
]


if __name__ == "__main__":
    sys.exit(main())
