"""The camera's photometric response and the log table built from it (thesis §6.3, §4.1).

The response — grabber reading against the light reaching the sensor — is measured as §6.3
does: one scene, the lens closed half a stop (or a stop) at a time, the mean reading of a few
constant-brightness areas in every image. Light is proportional to 1 / index² of the aperture
(eq. 4-2). Each area gives a curve over its own light range; the curves are slid along the
log-light axis onto each other where their readings overlap, checked for agreement, smoothness
and monotony, and turned into a :class:`~vislandmark.extraction.logtable.LogTable` by eq. 4-3
(:meth:`LogTable.from_response`: floor 10, ceiling 255; 1024 entries for a 10-bit grabber,
§7.1.1): :func:`~vislandmark.calibration.series.response_from_series`. This module holds the
result (:class:`ResponseCalibration`), the constants of the measurement, and
:func:`response_from_table`, which does the same from a written reading table such as
Table 4.1.

Readings are in grabber units (0..255, or 0..1023 for 10-bit); light is relative, scaled so that
the brightest row of a response is 255 as in Table 4.1; log gray levels are 0..255.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validate import check_choice
from .._yamlfile import read_text_file
from ..extraction.logtable import LogTable
from ._inputs import check_apertures

STOP = math.log10(2.0)
"""One stop (a factor 2 of light) in log10 units."""

SATURATED_FRACTION = 0.02
"""An area is saturated in an image when this fraction of its pixels (2 %) or more read the
grabber's maximum (255 or 1023): its mean is then no longer a measure of the light (§6.3 step 1
asks for the brightest area to *approach* 255)."""

DARK_READING = 2.0
"""Mean readings (8-bit units) at or under this are dropped from an area's curve: the noise is
clipped at 0 there and the mean no longer follows the light (§6.3 step 3 goes on "until all
readings have reached zero")."""

BLEND = 0.5
"""Stops over which an area's weight in the combined curve fades in at the ends of its range."""

FINE_STEP = 0.02
"""Step of the dense sampling of the combined curve (monotony check, end row), stops."""

THESIS_APERTURES = (1.4, 1.7, 2.0, 2.4, 2.8, 3.4, 4.0, 4.7, 5.6, 6.4, 8.0, 9.5)
"""The half-stop aperture indexes of Table 4.1."""


@dataclass(frozen=True, eq=False)
class AreaCurve:
    """The response measured at one constant-brightness area.

    Attributes
    ----------
    area : (x0, y0, x1, y1)
        The area, pixels, half-open (columns x0 <= x < x1, rows y0 <= y < y1).
    images : tuple of int
        Indexes of the images whose mean reading is on the curve (neither saturated nor dark).
    readings : ndarray of float, shape (K,)
        Mean reading of the area in those images.
    light : ndarray of float, shape (K,)
        Relative light of those samples on the common axis of the response (brightest row 255).
    offset : float
        Brightness of the area relative to the reference area (the one that reads highest),
        stops: 0 for the reference, negative for a darker area.
    """

    area: tuple[int, int, int, int]
    images: tuple[int, ...]
    readings: np.ndarray
    light: np.ndarray
    offset: float


@dataclass(frozen=True, eq=False)
class ResponseCalibration:
    """A measured camera response and the log table built from it (§6.3, eq. 4-3).

    Attributes
    ----------
    table : LogTable
        The conversion table (256 or 1024 entries), ``coefficients`` = (A, B) of eq. 4-3.
    light : ndarray of float, shape (N,)
        Relative light of the rows, brightest first, the brightest 255 (the scale of Table 4.1's
        object brightness column).
    readings : ndarray of float, shape (N,)
        Mean grabber reading of each row (the combined curve).
    spread : ndarray of float, shape (N,)
        Largest minus smallest reading of the areas covering each row, readings (0 where one area
        covers it).
    spread_levels : ndarray of float, shape (N,)
        The same spread in log gray levels (through the slope of the table at the row).
    areas : tuple of AreaCurve
        The curve of every area that contributed (empty for a written table).
    warnings : tuple of str
        Where the curves disagree, where a curve is not smooth, areas that were left out.
    """

    table: LogTable
    light: np.ndarray
    readings: np.ndarray
    spread: np.ndarray
    spread_levels: np.ndarray
    areas: tuple[AreaCurve, ...]
    warnings: tuple[str, ...]

    @property
    def disagreement(self) -> float:
        """Largest disagreement between the areas' curves, readings."""
        return float(self.spread.max()) if self.spread.size else 0.0

    @property
    def disagreement_levels(self) -> float:
        """Largest disagreement between the areas' curves, log gray levels."""
        return float(self.spread_levels.max()) if self.spread_levels.size else 0.0

    def save(self, path: str | Path, *, description: str = "") -> None:
        """Write the table as YAML that :meth:`LogTable.load` reads (:meth:`LogTable.save`)."""
        if not description:
            a, b = self.table.coefficients
            description = (
                f"measured response, {self.light.size} rows from reading "
                f"{self.readings[-1]:.1f} to {self.readings[0]:.1f}, "
                f"C = {a:.2f} log10(O) {'+' if b >= 0 else '-'} {abs(b):.2f} (thesis eq. 4-3)"
            )
        self.table.save(path, description=description)


def relative_light(apertures: Sequence[float]) -> np.ndarray:
    """Relative light of each aperture index, (index_0 / index)² (eq. 4-2), the first 1.

    >>> relative_light([1.4, 2.8, 5.6]).tolist()
    [1.0, 0.25, 0.0625]
    """
    a = np.asarray(apertures, dtype=float)
    return (a[0] / a) ** 2


def response_from_table(
    csv_path: str | Path,
    *,
    brightness: str = "half-stops",
    bits: int | None = None,
    floor: int = 10,
    ceiling: int = 255,
    name: str = "",
) -> ResponseCalibration:
    """Build the log table from a written reading table such as Table 4.1 (§4.1).

    The file is CSV with a header line; lines starting with '#' are comments. Columns (by name,
    any order): ``aperture_index`` and ``brightness_reading`` (required), ``object_brightness``
    (needed for ``brightness="column"``), others (such as ``log_brightness``) are ignored.

    Parameters
    ----------
    csv_path : str or Path
        The table.
    brightness : {"half-stops", "aperture", "column"}
        The light of each row. ``"half-stops"`` (default): each aperture index is rounded to the
        nearest half stop k from the brightest row, O = 255·2^(−k/2) — the full-precision values
        of Table 4.1's second column, which give the thesis's A = 148.0, B = −101.1.
        ``"aperture"``: O = 255·(index_0 / index)², eq. 4-2 with the marked f-numbers (1.7 is
        0.057 stop off a true half stop, so A = 147.3). ``"column"``: the ``object_brightness``
        column as written (rounded to integers in Table 4.1, which gives A = 150.5).
    bits : {8, 10} or None
        Grabber depth of the readings; None is 8 when every reading is at most 255, else 10.
    floor, ceiling : int
        Log levels of the dimmest and brightest row (eq. 4-3).
    name : str
        Name of the table; default the file's stem.

    Returns
    -------
    ResponseCalibration
        With no areas; ``spread`` is zero.

    Raises
    ------
    ValueError
        The file is missing or unreadable, a column is missing, a value is not a number (the
        message gives the line), fewer than 3 rows, apertures not positive or repeated, or
        readings that do not rise with the light.

    Examples
    --------
    Table 4.1 gives the thesis's constants (§4.1):

    >>> import tempfile, os
    >>> rows = "aperture_index,brightness_reading\\n" + "\\n".join(
    ...     f"{a},{r}" for a, r in zip(THESIS_APERTURES,
    ...                                (255, 237, 208, 176, 148, 121, 95, 70, 47, 29, 16, 9)))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = os.path.join(d, "t.csv"); _ = open(p, "w").write(rows)
    ...     [round(c, 1) for c in response_from_table(p).table.coefficients]
    [148.0, -101.1]
    """
    check_choice(brightness, "brightness", ("half-stops", "aperture", "column"))
    path = Path(csv_path)
    columns = _read_csv(path)
    for key in ("aperture_index", "brightness_reading"):
        if key not in columns:
            raise ValueError(f"{path}: missing column '{key}' (columns: {', '.join(columns)})")
    apertures = columns["aperture_index"]
    readings = columns["brightness_reading"]
    if apertures.size < 3:
        raise ValueError(f"{path}: {apertures.size} rows; a response needs at least 3")
    try:
        log_light = check_apertures(apertures, apertures.size)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if brightness == "column":
        if "object_brightness" not in columns:
            raise ValueError(f"{path}: missing column 'object_brightness' (brightness='column')")
        light = columns["object_brightness"]
    else:
        x = log_light - log_light.max()
        if brightness == "half-stops":
            x = -np.round(-x / (STOP / 2)) * (STOP / 2)
        light = 255.0 * 10.0**x
    if bits is None:
        bits = 8 if readings.max() <= 255 else 10
    check_choice(bits, "bits", (8, 10))
    order = np.argsort(-light, kind="stable")
    light, readings = light[order], readings[order]
    try:
        table = LogTable.from_response(
            readings, light, floor, ceiling, bits=bits, name=name or path.stem
        )
    except ValueError as exc:
        raise ValueError(f"{path}: {exc} (rows counted from the brightest, 0)") from None
    zeros = np.zeros(light.size)
    return ResponseCalibration(table, light, readings.astype(float), zeros, zeros, (), ())


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    text = read_text_file(path, kind="a CSV file")
    lines = [
        (n, ln.strip())
        for n, ln in enumerate(text.splitlines(), 1)
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not lines:
        raise ValueError(f"{path}: no header line (expected aperture_index,brightness_reading,...)")
    header = [h.strip() for h in lines[0][1].split(",")]
    values = []
    for n, ln in lines[1:]:
        cells = [c.strip() for c in ln.split(",")]
        if len(cells) != len(header):
            raise ValueError(f"{path}: line {n} has {len(cells)} values, the header {len(header)}")
        try:
            values.append([float(c) for c in cells])
        except ValueError:
            raise ValueError(
                f"{path}: line {n} holds a value that is not a number: {ln!r}"
            ) from None
    data = np.array(values, dtype=float).reshape(-1, len(header))
    return {h: data[:, i] for i, h in enumerate(header)}
