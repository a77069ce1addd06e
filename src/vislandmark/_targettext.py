"""The text of a target file (``docs/formats.md``, *The target file*), from a
:class:`~vislandmark.targets.Target`: :func:`target_yaml`, which
:func:`vislandmark.targets.save_target` writes and :func:`vislandmark.targets.load_target` reads
back."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ._targettypes import Identifier, Target


def target_yaml(target: Target) -> str:
    """The target as the text of a target file (see ``docs/formats.md``, *The target file*)."""
    lines = [f"name: {target.name}"]
    if target.description:
        lines.append(f"description: {_quote(target.description)}")
    lines.append("horizontal:")
    lines += _identifiers_yaml(target.horizontal, vertical=False)
    if target.vertical:
        lines.append("vertical:")
        lines += _identifiers_yaml(target.vertical, vertical=True)
    if target.geometry.aspect is not None:
        lines += ["geometry:", f"  aspect: {_range(target.geometry.aspect)}"]
    if tuple(target.anchor) != (0.5, 0.5):
        lines.append(f"anchor: {_range(target.anchor)}")
    if target.size is not None:
        lines.append(f"size: [{target.size[0]!r}, {target.size[1]!r}]")
    if target.bands:
        lines.append("bands:")
        for band in target.bands:
            body = _identifiers_yaml((band.identifier,), vertical=True)
            lines += [f"  - axis: {band.axis}", f"    clear: {band.clear:g}"]
            lines += ["  " + line for line in body]
    return "\n".join(lines) + "\n"


def _identifiers_yaml(idents: tuple[Identifier, ...], *, vertical: bool) -> list[str]:
    out = []
    many = len(idents) > 1
    for ident in idents:
        head = "  - " if many else "  "
        body = "    " if many else "  "
        keys = [
            f"step: {ident.step}",
            f"min_lines: {ident.min_lines}",
            f"exclusive: {'true' if ident.exclusive else 'false'}",
        ]
        if vertical:
            keys.append(f"margin: {ident.margin:g}")
            if ident.min_share:
                keys.append(f"min_share: {ident.min_share:g}")
        keys.append("edges:")
        out.append(head + keys[0])
        out += [body + k for k in keys[1:]]
        for rank, spec in enumerate(ident.edges):
            fields = []
            if spec.side is not None:
                fields.append(f"side: {'right' if spec.side > 0 else 'left'}")
            if spec.distance is not None:
                fields.append(f"distance: {_range(spec.distance)}")
            if spec.ratio is not None:
                fields.append(f"ratio: {_range(spec.ratio)}")
                fields.append(f"slack: {spec.slack:g}")
            fields.append(f"direction: {'rising' if spec.direction > 0 else 'falling'}")
            fields.append(f"contrast: {_range(spec.contrast)}")
            if spec.level is not None:
                fields.append(f"level: {_range(spec.level)}")
            comment = "  # the primary edge" if rank == 0 else ""
            out.append(f"{body}  - {fields[0]}{comment}")
            out += [f"{body}    {f}" for f in fields[1:]]
    return out


def _range(values) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
