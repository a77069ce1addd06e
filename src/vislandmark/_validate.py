"""Input checks shared by every public function.

Each check raises ``TypeError`` or ``ValueError`` whose message names the argument, the value
found and what is allowed, in the style of scikit-image's ``check_nD``.
"""

from __future__ import annotations

import numpy as np

MAX_PIXELS = 64_000_000
"""Largest frame accepted (pixels): 8000 x 8000. Larger arrays are refused before any work."""

CONTRAST_WINDOW = 9
"""Pixels a line needs for one edge measurement: the edge and 4 on each side (eq. 4-7)."""


def check_image(image, name: str = "image", *, dtypes=(np.uint8, np.uint16)) -> np.ndarray:
    """Return ``image`` as a 2-D array after checking its type, shape, size and dtype.

    Parameters
    ----------
    image : array_like
        The array to check.
    name : str
        Argument name used in messages.
    dtypes : tuple of numpy dtypes
        Allowed dtypes.

    Raises
    ------
    TypeError
        ``image`` is not a NumPy array or has a dtype not in ``dtypes``.
    ValueError
        ``image`` is not 2-D, is empty, or has more than :data:`MAX_PIXELS` pixels.
    """
    if not isinstance(image, np.ndarray):
        raise TypeError(f"The parameter `{name}` must be a NumPy array, got {type(image).__name__}")
    if image.ndim == 3 and image.shape[2] in (3, 4):
        raise ValueError(
            f"The parameter `{name}` must be a 2-dimensional gray image, got a colour image of "
            f"shape {image.shape}; convert it first with to_gray() "
            "(cv2.cvtColor with COLOR_BGR2GRAY)"
        )
    if image.ndim != 2:
        raise ValueError(
            f"The parameter `{name}` must be a 2-dimensional array, got shape {image.shape}"
        )
    if image.size == 0:
        raise ValueError(f"The parameter `{name}` is empty (shape {image.shape})")
    if image.size > MAX_PIXELS:
        raise ValueError(
            f"The parameter `{name}` has {image.size} pixels (shape {image.shape}); "
            f"at most {MAX_PIXELS} are accepted"
        )
    if image.dtype.type not in dtypes:
        allowed = ", ".join(np.dtype(d).name for d in dtypes)
        raise TypeError(f"The parameter `{name}` must have dtype {allowed}, got {image.dtype.name}")
    return image


def check_choice(value, name: str, choices) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"The parameter `{name}` must be one of {allowed}, got {value!r}")


def check_int(value, name: str, *, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as int after checking it is an integer within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"The parameter `{name}` must be an integer, got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"The parameter `{name}` must be in [{low}, {high}], got {value}")
    return value


def check_number(value, name: str, *, low: float | None = None, high: float | None = None) -> float:
    """Return ``value`` as float after checking it is a finite number within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"The parameter `{name}` must be a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"The parameter `{name}` must be finite, got {value}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"The parameter `{name}` must be in [{low}, {high}], got {value}")
    return value


def check_roi(roi, shape: tuple[int, int], name: str = "roi") -> tuple[int, int, int, int]:
    """Return ``roi`` as ``(x0, y0, x1, y1)`` after checking that it lies inside ``shape``.

    The region is half-open: columns ``x0 <= x < x1`` and rows ``y0 <= y < y1``.
    """
    try:
        x0, y0, x1, y1 = (int(v) for v in roi)
    except (TypeError, ValueError):
        raise TypeError(
            f"The parameter `{name}` must be four integers (x0, y0, x1, y1), got {roi!r}"
        ) from None
    height, width = shape
    if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
        raise ValueError(
            f"The parameter `{name}` = {(x0, y0, x1, y1)} must satisfy 0 <= x0 < x1 <= {width} "
            f"and 0 <= y0 < y1 <= {height}"
        )
    return x0, y0, x1, y1
