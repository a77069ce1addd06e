"""``vislandmark locate``: the vehicle's pose from the marks recognised in images and a map."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..apps.track import map_targets
from ..pose import MarkMap
from ..recognition.recognizer import Recognition
from ..targets import Target, builtin_targets
from ..tracking import Location, locate
from ..tracking.sightings import target_sizes
from ._drive import add_integrity_option, integrity_risk_from
from ._options import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    PRIOR_COVARIANCE,
    InputError,
    add_camera_option,
    add_json_option,
    add_max_pixels_option,
    add_prior_option,
    add_recognition_options,
    add_sigma_option,
    add_text_out_option,
    camera_for_frame,
    camera_from,
    display_name,
    max_pixels_from,
    open_output,
    parse_numbers,
    prior_from,
    recognize_each,
    recognizer_from,
    sigma_from,
    targets_from,
)

__all__ = ["PRIOR_COVARIANCE", "add_parser", "format_location", "location_json", "run"]


def add_parser(sub) -> None:
    """Register the command."""
    p = sub.add_parser(
        "locate",
        help="vehicle pose from the marks recognised in images and a map",
        description=(
            "Recognise the marks in each image, associate them with the map's marks and solve "
            "for the vehicle's position and heading (thesis App. A): three or more marks by least "
            "squares from the closed-form start; with --prior, one or two marks refine it. "
            "Marks of known size (a target's or a map mark's size) give their range from "
            "their apparent height: two of them fix the pose, or one with --heading. "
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
    add_camera_option(p)
    add_prior_option(
        p,
        "pose estimate: metres, metres, degrees (enables association by predicted bearing and "
        "one- or two-mark updates)",
    )
    p.add_argument(
        "--heading",
        metavar="DEG[,STD_DEG]",
        help="the vehicle's heading when known (a compass, the last pose), degrees "
        f"counter-clockwise from +x, and its standard deviation (default {HEADING_STD_DEG:g}°): "
        "one mark of known size then fixes the pose",
    )
    add_sigma_option(p)
    add_integrity_option(p)
    add_max_pixels_option(p)
    add_recognition_options(p)
    add_json_option(p, "print one JSON object per image on its own line")
    add_text_out_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Locate the vehicle in each image; 0 when all were read, 2 when one was not."""
    mark_map = MarkMap.load(args.map)
    camera = camera_from(args)
    prior = prior_from(args)
    sigma = sigma_from(args)
    risk = integrity_risk_from(args)
    max_pixels = max_pixels_from(args)
    targets = with_map_targets(targets_from(args), mark_map, args.map, "--map")
    recognizer = recognizer_from(args, camera, targets, frames=len(args.images))
    sizes = target_sizes(recognizer.targets)
    heading = heading_from(args)
    failed: list[str] = []
    said: set = set()
    with open_output(args.out, args.force) as out:
        for name, _, result, _ in recognize_each(args.images, recognizer, failed, max_pixels):
            height, width = result.shape
            fitted = camera_for_frame(camera, width, height, args.camera, said)
            location = locate(
                result.detections,
                fitted,
                mark_map,
                prior=prior,
                sigma=sigma,
                integrity_risk=risk,
                sizes=sizes,
                heading=heading,
            )
            if args.json:
                print(json.dumps(location_json(name, result, location)), file=out, flush=True)
            else:
                print(format_location(name, result, location), file=out, flush=True)
    return EXIT_BAD_INPUT if failed else EXIT_OK


HEADING_STD_DEG = 2.0
"""Standard deviation of a --heading given without one, degrees."""


def heading_from(args: argparse.Namespace) -> tuple[float, float] | None:
    """The --heading and its standard deviation, radians, or None."""
    if args.heading is None:
        return None
    expected = "expected DEG or DEG,STD_DEG (degrees, the std positive)"
    try:
        values = parse_numbers(args.heading, "--heading")
    except InputError:
        raise InputError(f"--heading {args.heading!r}: {expected}") from None
    if len(values) not in (1, 2) or (len(values) == 2 and values[1] <= 0):
        raise InputError(f"--heading {args.heading!r}: {expected}")
    std = values[1] if len(values) == 2 else HEADING_STD_DEG
    return float(np.radians(values[0])), float(np.radians(std))


def with_map_targets(targets: list[Target], mark_map, map_file: str, option: str) -> list[Target]:
    """``targets`` and the targets of the marks of ``mark_map`` (read from ``map_file``, the
    file ``option`` names) whose ``target`` is a target file, read relative to the map's folder
    (:func:`~vislandmark.apps.track.map_targets`)."""
    files = [m for m in mark_map.marks if m.target.endswith((".yaml", ".yml"))]
    names = {t.name for t in targets}
    if not files:
        return targets
    try:
        mapped = map_targets(
            MarkMap(tuple(files)), targets + builtin_targets(), folder=Path(map_file).parent
        )
    except ValueError as exc:
        raise InputError(f"{option} {display_name(map_file)}: {exc}") from None
    return targets + [t for t in mapped if t.name not in names]


def location_json(image: str, result: Recognition, location: Location) -> dict:
    """One image's pose (metres, degrees) and the use made of each detection, as JSON."""
    pose = None if location.pose is None else location.pose.to_json()
    if pose is not None and location.protection_m is not None:
        pose["protection_m"] = round(location.protection_m, 4)
    out: dict = {
        "image": str(image),
        "pose": pose,
        "method": location.method,
        "reason": location.why.value,
        "message": location.message,
        "poses_fit": location.count,
        "candidates": [
            {**p.to_json(), "probability": round(w, 4)}
            for p, w in zip(location.hypotheses, location.probabilities)
        ]
        if location.pose is None
        else [],
    }
    out["detections"] = [
        {
            **d.to_json(),
            "bearing_deg": round(float(np.degrees(b)), 3),
            "mark": m.id if m is not None else None,
            "status": st,
            "reason": why,
            "range_m": _metres(location.ranges, i),
            "range_sigma_m": _metres(location.range_sigmas, i),
        }
        for i, (d, b, m, st, why) in enumerate(
            zip(
                result.detections,
                location.bearings,
                location.marks,
                location.status,
                location.reasons,
            )
        )
    ]
    return out


def _metres(values: tuple[float, ...], i: int) -> float | None:
    """``values[i]`` rounded to 0.1 mm, or None when not measured."""
    if i >= len(values) or not np.isfinite(values[i]):
        return None
    return round(float(values[i]), 4)


def format_location(image: str, result: Recognition, location: Location) -> str:
    """A readable account of one image's pose (metres, degrees)."""
    lines = [f"{display_name(image)}: {len(result.detections)} detections"]
    for i, (d, b, m, st, why) in enumerate(
        zip(result.detections, location.bearings, location.marks, location.status, location.reasons)
    ):
        mark = m.id if m is not None else "-"
        rng, rng_sigma = _metres(location.ranges, i), _metres(location.range_sigmas, i)
        lines.append(
            f"  {d.target:<20} bearing {np.degrees(b):8.2f}°  mark {mark:<10} {st}"
            + (f" ({why})" if why else "")
            + (f"  range {rng:.3f} ± {rng_sigma:.3f} m" if rng is not None else "")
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
