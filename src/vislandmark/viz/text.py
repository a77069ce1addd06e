"""Pictures as text: an analysed line's edges (thesis Fig. 5.3 (d)) and a target as the
thesis's processing dialogue shows it (Fig. 5.2, 5.5)."""

from __future__ import annotations

import numpy as np

from .analysis import LineAnalysis


def format_line(analysis: LineAnalysis, span: tuple[int, int] | None = None) -> str:
    """The edges of one analysed line as a table, as thesis Fig. 5.3 (d) lists them."""
    start, stop = span if span is not None else (0, analysis.profile.shape[0])
    e = analysis.edges
    keep = (e.pos >= start) & (e.pos < stop)
    kind = "row" if analysis.axis == "rows" else "column"
    lines = [
        f"{kind} {analysis.index}, pixels {start}..{stop - 1}: {int(keep.sum())} edges "
        f"(|G| > {analysis.threshold}, contrast >= {analysis.min_contrast:g})",
        f"{'#':>3} {'position':>8} {'direction':>9} {'high':>7} {'low':>7} {'contrast':>8} "
        f"{'level':>7}",
    ]
    for n, i in enumerate(np.flatnonzero(keep), start=1):
        direction = "rising" if e.direction[i] > 0 else "falling"
        lines.append(
            f"{n:>3} {e.pos[i]:>8} {direction:>9} {e.high[i]:7.1f} {e.low[i]:7.1f} "
            f"{e.contrast[i]:8.1f} {e.level[i]:7.1f}"
        )
    return "\n".join(lines)


def format_target(target) -> str:
    """A target as the thesis's processing dialogue shows it (Fig. 5.2, 5.5), as text."""
    out = [f"{target.name}: {target.description}".rstrip(": ")]
    groups = [("horizontal", target.horizontal), ("vertical", target.vertical)]
    for axis, idents in groups:
        for n, ident in enumerate(idents):
            label = f"{axis}[{n}]" if len(idents) > 1 else axis
            extra = f", margin {ident.margin:g}" if axis == "vertical" else ""
            out.append(
                f"  {label}: step {ident.step}, min_lines {ident.min_lines}, "
                f"exclusive {'yes' if ident.exclusive else 'no'}{extra}"
            )
            out.append(
                f"    {'#':>2} {'role':<8} {'side':<6} {'distance/ratio':<22} "
                f"{'direction':<9} {'contrast':<14} {'level':<14}"
            )
            for k, spec in enumerate(ident.edges):
                role = "primary" if k == 0 else "second" if k == 1 else f"edge {k + 1}"
                side = "-" if spec.side is None else ("right" if spec.side > 0 else "left")
                if spec.distance is not None:
                    where = f"l1 {spec.distance[0]:g}..{spec.distance[1]:g} px"
                elif spec.ratio is not None:
                    where = f"l/l1 {spec.ratio[0]:g}..{spec.ratio[1]:g} ±{spec.slack:g} px"
                else:
                    where = "-"
                direction = "rising" if spec.direction > 0 else "falling"
                contrast = f"{spec.contrast[0]:g}..{spec.contrast[1]:g}"
                level = "-" if spec.level is None else f"{spec.level[0]:g}..{spec.level[1]:g}"
                out.append(
                    f"    {k + 1:>2} {role:<8} {side:<6} {where:<22} {direction:<9} "
                    f"{contrast:<14} {level:<14}"
                )
    if target.geometry.aspect is not None:
        low, high = target.geometry.aspect
        out.append(f"  geometry: aspect {low:g}..{high:g}")
    return "\n".join(out)
