"""The ``vislandmark`` command: recognise marks in images, list targets, run the demo."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import numpy as np

from . import __version__
from .logtable import LogTable, to_gray
from .recognizer import Recognition, Recognizer
from .targets import Target, builtin_targets, resolve_target, target_schema

EXIT_OK, EXIT_BAD_INPUT = 0, 2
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
    except (ValueError, TypeError, OSError) as exc:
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
        epilog="Exit status: 0 when every input was processed, 2 for bad input.",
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
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory, expected an image file")
    if not path.exists():
        raise InputError(f"{path}: no such file")
    data = np.fromfile(str(path), dtype=np.uint8) if path.stat().st_size else None
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data is not None else None
    if image is None:
        raise InputError(f"{path}: not a readable image (corrupt, truncated or unknown format)")
    if image.ndim == 3:
        image = to_gray(image[:, :, :3] if image.shape[2] == 4 else image)
    if table.bits == 8 and image.dtype != np.uint8:
        raise InputError(
            f"{path}: {image.dtype.name} image, but the table is 8-bit; give a "
            "10-bit table with --table"
        )
    if table.bits == 10 and image.dtype != np.uint16:
        raise InputError(f"{path}: {image.dtype.name} image, but the table is 10-bit (uint16)")
    return image


def _run_recognize(args) -> int:
    recognizer = _recognizer_from(args)
    status = EXIT_OK
    for name in args.images:
        try:
            frame = read_image(name, recognizer.table)
            start = time.perf_counter()
            result = recognizer.recognize(frame)
            elapsed = (time.perf_counter() - start) * 1000.0
        except (InputError, ValueError, TypeError) as exc:
            sys.stderr.write(f"vislandmark: error: {exc}\n")
            status = EXIT_BAD_INPUT
            continue
        if args.json:
            print(json.dumps(recognition_json(name, result, elapsed)), flush=True)
        else:
            print(format_recognition(name, result, elapsed), flush=True)
    return status


def recognition_json(image: str, result: Recognition, elapsed_ms: float) -> dict:
    """The JSON object of one image, as DESIGN.md specifies."""
    height, width = result.shape
    return {
        "image": str(image),
        "width": width,
        "height": height,
        "detections": [d.to_json() for d in result.detections],
        "elapsed_ms": round(elapsed_ms, 3),
    }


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
        help="list the built-in targets",
        description="List the built-in targets, or print the file format.",
    )
    p.add_argument(
        "--schema", action="store_true", help="print the JSON Schema of the target file format"
    )
    p.set_defaults(run=_run_targets)


def _run_targets(args) -> int:
    if args.schema:
        print(json.dumps(target_schema(), indent=2, ensure_ascii=False))
        return EXIT_OK
    for t in builtin_targets():
        edges = "+".join(str(len(i.edges)) for i in t.horizontal)
        vertical = "+".join(str(len(i.edges)) for i in t.vertical) or "-"
        print(f"{t.name:<20} edges h {edges:<5} v {vertical:<5} {t.description}")
    return EXIT_OK


def _add_demo(sub) -> None:
    from .synth import scene_names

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
    from . import synth, viz
    from .localize import Mark, MarkMap, locate

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene, view, _ = synth.lab_scene(args.scene)
    frame = synth.render_lab(args.scene, seed=args.seed)
    recognizer = Recognizer(builtin_targets())
    start = time.perf_counter()
    result = recognizer.recognize(frame.image)
    elapsed = (time.perf_counter() - start) * 1000.0
    camera = view.camera

    print(
        f"scene {args.scene!r}: {frame.image.shape[1]} x {frame.image.shape[0]}, "
        f"{len(frame.truth)} marks in view, recognised in {elapsed:.2f} ms"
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
    from .camera import Camera
    from .localize import MarkMap, Pose, locate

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
    status = EXIT_OK
    for name in args.images:
        try:
            frame = read_image(name, recognizer.table)
            result = recognizer.recognize(frame)
        except (InputError, ValueError, TypeError) as exc:
            sys.stderr.write(f"vislandmark: error: {exc}\n")
            status = EXIT_BAD_INPUT
            continue
        location = locate(
            result.detections, camera, mark_map, prior=prior, sigma=np.radians(args.sigma)
        )
        if args.json:
            print(json.dumps(location_json(name, result, location)), flush=True)
        else:
            print(format_location(name, result, location), flush=True)
    return status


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


COMMANDS: list[Callable] = [_add_demo, _add_recognize, _add_locate, _add_targets]


if __name__ == "__main__":
    sys.exit(main())
