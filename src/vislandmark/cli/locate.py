"""``vislandmark locate``: the vehicle's pose from the marks recognised in images and a map."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..pose import Camera, Location, MarkMap, Pose, locate
from ..recognition.recognizer import Recognition
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    InputError,
    add_json_option,
    add_recognition_options,
    add_text_out_option,
    display_name,
    open_output,
    parse_numbers,
    recognize_each,
    recognizer_from,
)

PRIOR_COVARIANCE = np.diag([0.25, 0.25, np.radians(10.0) ** 2])
"""Covariance given to a --prior: (0.5 m)² in x and y, (10°)² in heading, radians²."""


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "locate",
        help="vehicle pose from the marks recognised in images and a map",
        description=(
            "Recognise the marks in each image, associate them with the map's marks and solve "
            "for the vehicle's position and heading (thesis App. A): three or more marks by least "
            "squares from the closed-form start; with --prior, one or two marks refine it. "
            "Positions in metres, headings and bearings in degrees (counter-clockwise, "
            "bearings positive to the left of the optical axis)."
        ),
        epilog="Exit status: 0 when every image was processed (with or without a pose), "
        "2 for bad input.",
    )
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files")
    p.add_argument(
        "--map",
        required=True,
        metavar="FILE",
        help="YAML map: marks: [{id, target, x, y (metres), height? (metres), facing? "
        "(degrees)}]; see docs/formats.md, 'The map file'",
    )
    p.add_argument(
        "--camera",
        metavar="FILE",
        help="intrinsics YAML ('vislandmark calibrate intrinsics' writes it); default: the "
        "thesis's camera, 512 x 480 pixels, 30.8 x 23.3 degrees",
    )
    p.add_argument(
        "--prior",
        metavar="X,Y,HEADING",
        help="pose estimate: metres, metres, degrees (enables association by "
        "predicted bearing and one- or two-mark updates)",
    )
    p.add_argument(
        "--sigma",
        type=float,
        default=0.5,
        metavar="DEGREES",
        help="bearing noise, degrees, 1 sigma (default 0.5)",
    )
    add_recognition_options(p)
    add_json_option(p, "print one JSON object per image on its own line")
    add_text_out_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Locate the vehicle in each image; 0 when all were read, 2 when one was not."""
    mark_map = MarkMap.load(args.map)
    camera = Camera.load(args.camera) if args.camera else Camera.thesis()
    prior = None
    if args.prior:
        try:
            x, y, heading = parse_numbers(args.prior, "--prior", 3)
        except InputError:
            raise InputError(
                f"--prior {args.prior!r}: expected X,Y,HEADING (m, m, degrees)"
            ) from None
        prior = Pose(x, y, np.radians(heading), PRIOR_COVARIANCE)
    if not 0 < args.sigma <= 45:
        raise InputError(f"--sigma {args.sigma}: expected a bearing noise in (0, 45] degrees")
    recognizer = recognizer_from(args)
    failed: list[str] = []
    with open_output(args.out) as out:
        for name, _, result, _ in recognize_each(args.images, recognizer, failed):
            location = locate(
                result.detections, camera, mark_map, prior=prior, sigma=np.radians(args.sigma)
            )
            if args.json:
                print(json.dumps(location_json(name, result, location)), file=out, flush=True)
            else:
                print(format_location(name, result, location), file=out, flush=True)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def location_json(image: str, result: Recognition, location: Location) -> dict:
    """One image's pose (metres, degrees) and the use made of each detection, as JSON."""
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


def format_location(image: str, result: Recognition, location: Location) -> str:
    """A readable account of one image's pose (metres, degrees)."""
    lines = [f"{display_name(image)}: {len(result.detections)} detections"]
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
