"""Gray-scale manipulation: frame-grabber reading to logarithmic gray level (thesis §3.4.1, §4.1).

A :class:`LogTable` maps every reading of an 8-bit (256 entries) or 10-bit (1024 entries) grabber
to a log gray level on the 0..255 scale, C = A·log10(O) + B (eq. 4-3), so that a constant brightness
*ratio* across an edge gives a constant *difference* of levels whatever the illumination.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .._engine import kernels, resolve_engine
from .._resources import data_dir
from .._validate import check_image, check_int
from .._yamlfile import read_yaml_mapping

THESIS_TABLE = "pulnix-tm450-matrox.yaml"
MAX_TABLE_FILE_BYTES = 1_000_000


@dataclass(frozen=True, eq=False)
class LogTable:
    """Lookup table from grabber reading to log gray level.

    Parameters
    ----------
    values : ndarray of uint8, shape (256,) or (1024,)
        ``values[r]`` is the log gray level (0..255) of reading ``r``.
    floor : int
        Lowest trustworthy log level (the thesis uses 10, §4.1). Areas under it are too dark to
        measure; :meth:`dark_fraction` reports how much of a frame they cover.
    name : str
        Name for messages and files.
    coefficients : tuple of float or None
        ``(A, B)`` of eq. 4-3 when the table was built by :meth:`from_response`.

    Examples
    --------
    >>> table = LogTable.thesis()
    >>> table.bits, int(table.values[148]), int(table.values[255])
    (8, 167, 255)
    """

    values: np.ndarray
    floor: int = 10
    name: str = ""
    coefficients: tuple[float, float] | None = field(default=None)

    def __post_init__(self) -> None:
        values = np.asarray(self.values)
        if values.ndim != 1 or values.shape[0] not in (256, 1024):
            raise ValueError(
                f"The parameter `values` must have 256 (8-bit) or 1024 (10-bit) entries, "
                f"got shape {values.shape}"
            )
        if values.dtype != np.uint8:
            if (
                not np.issubdtype(values.dtype, np.integer)
                or values.min() < 0
                or values.max() > 255
            ):
                raise ValueError("The parameter `values` must hold integers from 0 to 255")
            values = values.astype(np.uint8)
        values = np.ascontiguousarray(values)
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "floor", check_int(self.floor, "floor", low=0, high=255))

    @property
    def bits(self) -> int:
        """Reading depth in bits: 8 or 10."""
        return 8 if self.values.shape[0] == 256 else 10

    @property
    def max_reading(self) -> int:
        """Largest grabber reading the table accepts: 255 or 1023."""
        return self.values.shape[0] - 1

    @classmethod
    def thesis(cls) -> LogTable:
        """The thesis's table (Appendix C), shipped as ``calibration/pulnix-tm450-matrox.yaml``."""
        return cls.load(data_dir("calibration") / THESIS_TABLE)

    @classmethod
    def load(cls, path: str | Path) -> LogTable:
        """Read a table written by :meth:`save` (YAML: ``bits``, ``floor``, ``convert``).

        ``convert`` is the list of levels indexed by reading, either flat or as rows (the shipped
        files write 16 to a row). Any problem raises ``ValueError`` naming the file and the key.
        """
        path = Path(path)
        data = read_yaml_mapping(path, max_bytes=MAX_TABLE_FILE_BYTES)
        unknown = set(data) - {
            "name",
            "description",
            "bits",
            "floor",
            "interpolated",
            "convert",
            "coefficients",
            "source",
        }
        if unknown:
            raise ValueError(f"{path}: unknown key(s) {sorted(unknown)}")
        if "convert" not in data:
            raise ValueError(f"{path}: missing key 'convert' (the list of log levels by reading)")
        convert = data["convert"]
        if not isinstance(convert, list):
            raise ValueError(f"{path}: 'convert' must be a list of integers")
        flat = []
        for item in convert:
            flat.extend(item if isinstance(item, list) else [item])
        if not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in flat):
            raise ValueError(f"{path}: 'convert' must hold integers from 0 to 255")
        bits = data.get("bits", 8 if len(flat) == 256 else 10)
        if bits not in (8, 10) or len(flat) != 2**bits:
            raise ValueError(
                f"{path}: 'convert' has {len(flat)} entries; 'bits: {bits}' needs "
                f"{2**bits if bits in (8, 10) else '256 or 1024'}"
            )
        floor = data.get("floor", 10)
        if not isinstance(floor, int) or not 0 <= floor <= 255:
            raise ValueError(f"{path}: 'floor' must be an integer from 0 to 255, got {floor!r}")
        coefficients = data.get("coefficients")
        if coefficients is not None:
            if not (
                isinstance(coefficients, list)
                and len(coefficients) == 2
                and all(isinstance(c, (int, float)) for c in coefficients)
            ):
                raise ValueError(f"{path}: 'coefficients' must be two numbers [A, B]")
            coefficients = (float(coefficients[0]), float(coefficients[1]))
        name = str(data.get("name", path.stem))
        return cls(
            np.array(flat, dtype=np.uint8), floor=floor, name=name, coefficients=coefficients
        )

    def save(self, path: str | Path, *, description: str = "") -> None:
        """Write the table as YAML that :meth:`load` reads (16 levels to a row)."""
        values = [int(v) for v in self.values]
        lines = [f"name: {self.name or Path(path).stem}"]
        if description:
            lines.append(f"description: {json.dumps(description)}")
        lines += [f"bits: {self.bits}", f"floor: {self.floor}"]
        if self.coefficients is not None:
            lines.append(f"coefficients: [{self.coefficients[0]:.4f}, {self.coefficients[1]:.4f}]")
        lines.append("convert:")
        for start in range(0, len(values), 16):
            row = ", ".join(str(v) for v in values[start : start + 16])
            lines.append(f"  - [{row}]  # readings {start}..{start + 15}")
        Path(path).write_text("\n".join(lines) + "\n")

    @classmethod
    def from_response(
        cls,
        readings,
        brightness,
        floor: int = 10,
        ceiling: int = 255,
        *,
        bits: int = 8,
        name: str = "",
    ) -> LogTable:
        """Build a table from a measured camera response, as §4.1 does with Table 4.1.

        The log level of each measured row is C = A·log10(O) + B (eq. 4-3), with A and B fixed so
        that the brightest row gives ``ceiling`` and the dimmest row gives ``floor``. Readings
        between measured rows are converted by piecewise-linear interpolation; readings above the
        brightest row give ``ceiling``; readings under ``floor`` (in 8-bit units) are left
        unchanged, as the thesis does; readings between the floor and the dimmest measured
        reading give ``floor``.

        Parameters
        ----------
        readings : array_like of int, shape (N,)
            Grabber readings, 0..2**bits - 1.
        brightness : array_like of float, shape (N,)
            Relative object brightness of the same rows (any positive unit; only ratios matter),
            e.g. 255·2^(−k/2) for the k-th half stop.
        floor, ceiling : int
            Log levels of the dimmest and the brightest row, 0 <= floor < ceiling <= 255.
        bits : {8, 10}
            Reading depth; the table has 2**bits entries.
        name : str
            Name of the table.

        Returns
        -------
        LogTable
            With ``coefficients == (A, B)``.

        Raises
        ------
        ValueError
            Fewer than 3 rows, lengths differ, a value out of range, or readings that do not
            rise strictly with brightness (the message names the row, counted from 0).

        References
        ----------
        Thesis §4.1, eq. 4-2 and 4-3, Table 4.1 (A = 148, B = -101.4).
        """
        bits = check_int(bits, "bits", low=8, high=10)
        if bits not in (8, 10):
            raise ValueError(f"The parameter `bits` must be 8 or 10, got {bits}")
        floor = check_int(floor, "floor", low=0, high=254)
        ceiling = check_int(ceiling, "ceiling", low=1, high=255)
        if floor >= ceiling:
            raise ValueError(f"`floor` ({floor}) must be below `ceiling` ({ceiling})")
        max_reading = 2**bits - 1
        readings = np.asarray(readings, dtype=float)
        brightness = np.asarray(brightness, dtype=float)
        if readings.ndim != 1 or brightness.ndim != 1 or readings.shape != brightness.shape:
            raise ValueError(
                "`readings` and `brightness` must be 1-D and of one length, got shapes "
                f"{readings.shape} and {brightness.shape}"
            )
        if readings.size < 3:
            raise ValueError(f"a response needs at least 3 rows, got {readings.size}")
        for i, (r, o) in enumerate(zip(readings, brightness)):
            if not np.isfinite(r) or not 0 <= r <= max_reading:
                raise ValueError(f"row {i}: reading {r:g} is outside 0..{max_reading}")
            if not np.isfinite(o) or o <= 0:
                raise ValueError(f"row {i}: brightness {o:g} must be a positive number")
        order = np.argsort(brightness, kind="stable")
        for a, b in zip(order[:-1], order[1:]):
            if brightness[b] == brightness[a]:
                raise ValueError(f"rows {a} and {b} have the same brightness {brightness[a]}")
            if readings[b] <= readings[a]:
                raise ValueError(
                    f"row {b}: reading {readings[b]:g} at brightness {brightness[b]:g} does not "
                    f"rise above row {a}'s {readings[a]:g} at brightness {brightness[a]:g}; the "
                    "response must be monotone"
                )
        log_o = np.log10(brightness[order])
        r_sorted = readings[order]
        slope = (ceiling - floor) / (log_o[-1] - log_o[0])
        offset = ceiling - slope * log_o[-1]
        levels = slope * log_o + offset

        scale = 255.0 / max_reading
        all_readings = np.arange(max_reading + 1, dtype=float)
        values = np.interp(all_readings, r_sorted, levels)
        floor_reading = floor / scale
        values = np.where(all_readings < r_sorted[0], float(floor), values)
        values = np.where(all_readings < floor_reading, all_readings * scale, values)
        values = np.clip(np.floor(values + 0.5), 0, 255).astype(np.uint8)
        return cls(values, floor=floor, name=name, coefficients=(float(slope), float(offset)))

    def apply(self, frame: np.ndarray, *, engine: str = "auto") -> np.ndarray:
        """Convert a frame of grabber readings to a log image.

        Parameters
        ----------
        frame : ndarray, shape (H, W)
            uint8 readings for an 8-bit table, uint16 readings 0..1023 for a 10-bit table.
            Colour frames are refused; convert them first with :func:`vislandmark.to_gray`.
        engine : {"auto", "numpy", "numba"}
            Who looks up 10-bit readings: a compiled kernel (the ``fast`` extra), NumPy, or the
            kernel when Numba is installed (the same result). 8-bit readings go through
            ``cv2.LUT``.

        Returns
        -------
        ndarray of uint8, shape (H, W)
            Log gray levels, 0..255.

        Raises
        ------
        TypeError
            The dtype does not suit the table (float, int32, bool, or uint16 for an 8-bit table).
        ValueError
            Wrong shape, or a uint16 reading above 1023.

        Examples
        --------
        >>> import numpy as np
        >>> LogTable.thesis().apply(np.array([[0, 9, 148, 255]], dtype=np.uint8))
        array([[  0,   9, 167, 255]], dtype=uint8)
        """
        engine = resolve_engine(engine)
        if self.bits == 8:
            frame = check_image(frame, "frame", dtypes=(np.uint8,))
            if not frame.flags.c_contiguous:
                frame = np.ascontiguousarray(frame)
            return cv2.LUT(frame, self.values)
        frame = check_image(frame, "frame", dtypes=(np.uint16,))
        if engine == "numba":
            native = np.ascontiguousarray(frame.astype(np.uint16, copy=False))  # byte order too
            log, top = kernels("extraction").lookup(native, self.values)
        else:
            top, log = frame.max(), None
        if top > self.max_reading:
            raise ValueError(
                f"The parameter `frame` holds reading {int(top)}, above {self.max_reading}, the "
                f"largest of this {self.bits}-bit table"
            )
        return log if log is not None else self.values.take(frame)

    def dark_fraction(self, log: np.ndarray) -> float:
        """Fraction (0..1) of a log image under :attr:`floor`, too dark to measure (§4.1)."""
        log = check_image(log, "log", dtypes=(np.uint8,))
        return float(np.count_nonzero(log < self.floor)) / log.size
