"""``vislandmark calibrate``: the camera response (a log table) or the lens intrinsics."""

from __future__ import annotations

import argparse

import numpy as np

from ..calibration import (
    calibrate_intrinsics,
    compare_with_debevec,
    response_from_series,
    response_from_table,
)
from ..sources import read_image
from ._options import (
    EXIT_OK,
    InputError,
    Parser,
    add_out_option,
    check_new_output,
    display_name,
    parse_box,
    parse_numbers,
    parse_pair,
)

DESCRIPTION = (
    "Calibrate the image acquisition system. 'response' measures how the grabber's "
    "readings follow the light (thesis §6.3) and writes the log conversion table that "
    "'recognize --table' reads; 'intrinsics' measures focal lengths, principal point "
    "and lens distortion from chessboard photographs and writes a camera file."
)

RESPONSE_DESCRIPTION = """\
Measure the camera response and build the log conversion table, C = A log10(O) + B
(thesis eq. 4-3): the brightest row gives 255, the dimmest row (reading 10) the
floor 10; readings under the floor are left unchanged.

From images (§6.3): photograph one scene from one place, the brightest area to be
measured approaching 255 at the widest aperture, then close the lens half a stop
(or a stop) at a time until the readings reach zero; give the aperture index of
each image in the same order. The light is taken as proportional to 1/index^2
(eq. 4-2). A few constant-brightness areas (--area, or found automatically) are
averaged in each image; their curves are slid onto one another where their
readings overlap and checked for agreement, smoothness and monotony.

From a written table (--table): a CSV with the columns aperture_index and
brightness_reading (optionally object_brightness), '#' comment lines, such as
Table 4.1 of the thesis."""

RESPONSE_EPILOG = """\
examples:
  vislandmark calibrate response f*.png --apertures 1.4,1.7,2,2.4,2.8,3.4,4,4.7,5.6,6.4,8,9.5 \
-o camera.yaml
  vislandmark calibrate response --table table_4_1.csv -o thesis.yaml

Exit status: 0 when the table was made (warnings are printed), 2 for bad input
(an unreadable image, a saturated or empty area, a curve that is not monotone)."""

INTRINSICS_DESCRIPTION = """\
Calibrate the lens from photographs of a flat printed chessboard in different
poses (tilted, near the corners of the view), all of one size: corners found by
OpenCV (findChessboardCorners, cornerSubPix), then calibrateCamera. Images where
the board is not found are listed and left out; at least 3 must remain. Prints the
intrinsics, the RMS reprojection error and each image's error, and writes a camera
file (fx, fy, cx, cy, distortion k1 k2 p1 p2 k3, size, rms) for the bearings; see
docs/formats.md, 'The camera file'."""

INTRINSICS_EPILOG = """\
example:
  vislandmark calibrate intrinsics left*.jpg --board 9x6 --square 0.025 -o camera.yaml

Exit status: 0 when the camera was calibrated, 2 for bad input (an unreadable
image, images of different sizes, the board found in fewer than 3 images)."""


def add_parser(sub) -> None:
    """Register the command and its two calibrations."""
    p = sub.add_parser(
        "calibrate",
        help="measure the camera response (log table) or the lens intrinsics",
        description=DESCRIPTION,
        epilog="Run 'vislandmark calibrate COMMAND --help' for each one's options.",
    )
    p.set_defaults(run=lambda args: _print_help(p))
    steps = p.add_subparsers(title="calibrations", metavar="COMMAND", parser_class=Parser)
    _add_response(steps)
    _add_intrinsics(steps)


def read_series(paths: list[str], bits: int | None = None) -> list[np.ndarray]:
    """The image files as gray frames, all of the depth ``bits`` or, without it, of the first."""
    images: list[np.ndarray] = []
    for path in paths:
        if bits is None and images:
            bits = 8 if images[0].dtype == np.uint8 else 10
        images.append(read_image(path, bits=bits))
    return images


def _print_help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return EXIT_OK


def _add_response(steps) -> None:
    r = steps.add_parser(
        "response",
        help="camera response -> log conversion table (thesis §6.3, §4.1)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=RESPONSE_DESCRIPTION,
        epilog=RESPONSE_EPILOG,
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
        help="a constant-brightness area, pixels, half-open (repeatable); default: up to 4 flat "
        "areas of different brightness found in the brightest image",
    )
    r.add_argument(
        "--table", metavar="CSV", help="build the table from a written reading table instead"
    )
    r.add_argument(
        "--brightness",
        choices=("half-stops", "aperture", "column"),
        default="half-stops",
        help="with --table, the light of each row: half-stops = 255*2^(-k/2) for the k-th half "
        "stop (default; gives the thesis's A = 148.0, B = -101.1), aperture = 1/index^2 of "
        "the marked index, column = the object_brightness column as written",
    )
    r.add_argument(
        "--bits",
        type=int,
        choices=(8, 10),
        default=None,
        help="grabber depth, bits: 8 (256 entries) or 10 (1024 entries); default from the input",
    )
    r.add_argument(
        "--step",
        type=float,
        default=0.5,
        metavar="STOPS",
        help="spacing of the table's rows, stops (default 0.5, half stops as Table 4.1)",
    )
    r.add_argument(
        "--tolerance",
        type=float,
        default=3.0,
        metavar="LEVELS",
        help="warn when the areas disagree by more than this many log levels (default 3)",
    )
    r.add_argument(
        "--debevec",
        action="store_true",
        help="also recover the response with OpenCV's Debevec method and print the difference "
        "in log levels (it needs a scene with a wide spread of brightness, such as a wall "
        "lit unevenly; a few flat patches leave it underdetermined)",
    )
    r.add_argument("--name", default="", help="name written into the table file")
    add_out_option(
        r,
        "FILE",
        "write the table here (YAML, for 'recognize --table'); without it nothing is written",
    )
    r.set_defaults(run=run_response)


def _add_intrinsics(steps) -> None:
    i = steps.add_parser(
        "intrinsics",
        help="focal lengths, principal point and distortion from chessboard photographs",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=INTRINSICS_DESCRIPTION,
        epilog=INTRINSICS_EPILOG,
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
        metavar="METRES",
        help="side of one square, metres (default 0.025); sets only the unit of the poses",
    )
    i.add_argument(
        "--fix-k3",
        action="store_true",
        help="hold the third radial distortion coefficient at 0 (narrow lenses, few images)",
    )
    i.add_argument("--name", default="", help="name written into the camera file")
    add_out_option(i, "FILE", "write the camera here (YAML); without it nothing is written")
    i.set_defaults(run=run_intrinsics)


def run_response(args: argparse.Namespace) -> int:
    """Build the log table from a series of images or a written table; print and write it."""
    check_new_output(args.out, args.force)
    images = apertures = None
    if args.table:
        if args.images or args.apertures or args.area or args.debevec:
            raise InputError(
                "--table: give either IMAGE files with --apertures, or --table, not both"
            )
        result = response_from_table(
            args.table, brightness=args.brightness, bits=args.bits, name=args.name
        )
        source = display_name(args.table)
    else:
        if not args.images:
            raise InputError("IMAGE: give the series of images with --apertures, or --table CSV")
        if not args.apertures:
            raise InputError("--apertures: give the aperture index of each image, e.g. 1.4,2,2.8")
        apertures = parse_numbers(args.apertures, "--apertures")
        if len(apertures) != len(args.images):
            raise InputError(f"--apertures: {len(apertures)} values for {len(args.images)} images")
        areas = [parse_box(a, "--area") for a in args.area] if args.area else None
        images = read_series(args.images, args.bits)
        result = response_from_series(
            images,
            apertures,
            areas,
            bits=args.bits or (8 if images[0].dtype == np.uint8 else 10),
            step=args.step,
            tolerance=args.tolerance,
            names=args.images,
            name=args.name,
        )
        source = f"{len(images)} images"
    _print_response(result, source)
    if args.debevec:
        cmp = compare_with_debevec(images, apertures, result)
        rms = float(np.sqrt(np.mean(cmp.difference_levels**2)))
        print(
            f"  Debevec (OpenCV) over readings {cmp.readings[0]}..{cmp.readings[-1]}: differs "
            f"by at most {cmp.max_difference:.2f} log levels (rms {rms:.2f})"
        )
    if args.out:
        result.save(args.out)
        print(f"wrote {display_name(args.out)}")
    return EXIT_OK


def _print_response(result, source: str) -> None:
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


def run_intrinsics(args: argparse.Namespace) -> int:
    """Calibrate the lens from chessboard photographs; print and write the camera."""
    check_new_output(args.out, args.force)
    board = parse_pair(args.board, "--board", "COLSxROWS", 2, 100)
    images = read_series(args.images)
    result = calibrate_intrinsics(
        images, board, args.square, names=args.images, fix_k3=args.fix_k3, name=args.name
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
    for name, err in result.errors.items():
        print(f"  {err:7.3f} px  {display_name(name)}")
    for name in result.rejected:
        print(f"  warning: board not found in {display_name(name)}; left out")
    if args.out:
        result.save(args.out)
        print(f"wrote {display_name(args.out)}")
    return EXIT_OK
