"""The target's types (thesis §5.1, Fig. 5.2): an edge, an identifier, the geometry checks, a
band and the target, as :mod:`vislandmark.targets` reads them from a target file and exports
them (``docs/formats.md``, *The target file*)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EdgeSpec:
    """One edge of an identifier, with its allowances (thesis Fig. 5.2).

    Attributes
    ----------
    direction : int
        +1 rising (dark to bright along the scan), −1 falling.
    contrast : (float, float)
        Inclusive range of ΔB = high − low, log gray levels.
    side : int or None
        +1 right of (below, for columns) the primary edge, −1 left (above); None for the primary.
    distance : (float, float) or None
        Pixels from the primary edge, inclusive: the second edge only (l1).
    ratio : (float, float) or None
        l_k / l1 for the third and later edges (eq. 5-8).
    slack : float
        Px of eq. 5-8, pixels: l1·Rmin − Px < l_k < l1·Rmax + Px.
    level : (float, float) or None
        This edge's level minus the primary edge's level (H of Fig. 5.2), log gray levels;
        None accepts any.
    """

    direction: int
    contrast: tuple[float, float]
    side: int | None = None
    distance: tuple[float, float] | None = None
    ratio: tuple[float, float] | None = None
    slack: float = 0.0
    level: tuple[float, float] | None = None


@dataclass(frozen=True)
class Identifier:
    """An edge sequence searched along lines (rows or columns).

    Attributes
    ----------
    edges : tuple of EdgeSpec
        Primary edge first; the order is the search order.
    step : int
        Scan every ``step``-th line.
    min_lines : int
        Lines that must carry the feature at one place for a find to count.
    exclusive : bool
        When true, no other edge may lie between the outermost matched edges (thesis §7.1.2,
        Fig. 7.3).
    margin : float
        Vertical identifiers: the local area is the horizontal find's box grown on every side
        (left, right, above and below) by this fraction of its width, the span of its matched
        edges; see ``docs/formats.md``, *The target file*.
    min_share : float
        Vertical identifiers: lines a find needs besides ``min_lines``, as a fraction of the
        horizontal find's width (a feature crossed down its columns carries as many columns
        as it is wide, at any distance); 0 asks for none.
    """

    edges: tuple[EdgeSpec, ...]
    step: int = 1
    min_lines: int = 4
    exclusive: bool = False
    margin: float = 0.5
    min_share: float = 0.0


@dataclass(frozen=True)
class Geometry:
    """Checks on the found pattern (thesis §7.1.2, third step).

    Attributes
    ----------
    aspect : (float, float) or None
        Inclusive range of extent height / width, the extent being the union of the horizontal
        and vertical finds' boxes.
    """

    aspect: tuple[float, float] | None = None


@dataclass(frozen=True)
class Band:
    """A band of the mark that a find must show, with nothing beside it (thesis §7.1.2, Fig. 7.3).

    Attributes
    ----------
    axis : {"rows", "cols"}
        Which lines cross the band.
    identifier : Identifier
        Its edge sequence; ``margin``: it is looked for in the horizontal find's box grown on
        every side by this fraction of the box's width; ``min_lines``: lines that must carry it.
    clear : float
        A line carries the band when the identifier matches there and no other edge lies on
        the line within ``clear`` times the horizontal find's width beyond its outermost
        matched edges (``exclusive``, as for any identifier, rules out edges between them).
    """

    axis: str
    identifier: Identifier
    clear: float = 0.25


@dataclass(frozen=True)
class Target:
    """A target: what detections report as ``target``, and how to find it."""

    name: str
    horizontal: tuple[Identifier, ...]
    vertical: tuple[Identifier, ...] = ()
    geometry: Geometry = Geometry()
    description: str = ""
    source: str = ""
    anchor: tuple[float, float] = (0.5, 0.5)
    """The mark's reference point (``Detection.center``) as fractions (fx, fy) of the width
    and height of the extent, the union of the horizontal and vertical finds' boxes, from its
    top-left corner."""
    bands: tuple[Band, ...] = ()
    """Every one must be found around a horizontal find for it to count (:class:`Band`)."""
    size: tuple[float, float] | None = None
    """(width, height), metres: the physical extent a detection's ``extent`` spans, which
    gives a range from its apparent size; None when not known."""
