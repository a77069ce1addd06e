"""Input checks shared by every public function.

Each check raises ``TypeError`` or ``ValueError`` whose message names the argument, the value
found and what is allowed, in the style of scikit-image's ``check_nD``.
"""

from __future__ import annotations

import numpy as np

MAX_PIXELS = 64_000_000
"""Largest frame accepted, pixels (64 megapixels, 8000 x 8000): larger arrays are refused before
any work, and image files or bag messages that declare more, before they are decoded."""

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


def check_type(value, name: str, types, *, optional: bool = False):
    """Return ``value`` after checking it is an instance of ``types`` (a class or a tuple).

    With ``optional``, None is accepted too. The message names the parameter, the classes
    allowed and the value found: ``The parameter `camera` must be a Camera, got 3``.
    """
    if optional and value is None:
        return value
    if not isinstance(value, types):
        kinds = types if isinstance(types, tuple) else (types,)
        allowed = " or ".join(k.__name__ for k in kinds) + (" or None" if optional else "")
        shown = repr(value)
        if len(shown) > 80:
            shown = f"a {type(value).__name__}"
        raise TypeError(f"The parameter `{name}` must be a {allowed}, got {shown}")
    return value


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


def check_box(
    box, shape: tuple[int, int], name: str = "box", *, image: str = "the frame", min_size: int = 1
) -> tuple[int, int, int, int]:
    """Return ``box`` as ``(x0, y0, x1, y1)`` after checking that it lies inside ``shape``.

    The box is half-open, pixels: columns ``x0 <= x < x1`` and rows ``y0 <= y < y1``.

    Parameters
    ----------
    box : sequence of 4 integers
        The box to check.
    shape : (int, int)
        (height, width) of the frame, pixels.
    name : str
        Argument name used in messages (``"roi"``, ``"box"``, ``"areas[2]"``).
    image : str
        The frame in messages (``"the frame"``, a file name).
    min_size : int
        Smallest width and height accepted, pixels.

    Raises
    ------
    TypeError
        ``box`` is not four integers.
    ValueError
        ``box`` has no pixels (``x1 <= x0`` or ``y1 <= y0``), reaches outside the frame, or is
        narrower or lower than ``min_size``.
    """
    try:
        if isinstance(box, (str, bytes)):
            raise TypeError
        values = tuple(box)
        if len(values) != 4 or any(isinstance(v, bool) or int(v) != v for v in values):
            raise TypeError
        x0, y0, x1, y1 = (int(v) for v in values)
    except (TypeError, ValueError, OverflowError):
        raise TypeError(
            f"The parameter `{name}` must be four integers (x0, y0, x1, y1), got {box!r}"
        ) from None
    height, width = shape
    found = (x0, y0, x1, y1)
    need = f"need 0 <= x0 < x1 <= {width} and 0 <= y0 < y1 <= {height}"
    if x1 <= x0 or y1 <= y0:
        raise ValueError(
            f"The parameter `{name}` = {found} has no pixels (x1 <= x0 or y1 <= y0) in {image} "
            f"({width} x {height}); {need}"
        )
    if x0 < 0 or y0 < 0 or x1 > width or y1 > height:
        raise ValueError(
            f"The parameter `{name}` = {found} reaches outside {image} ({width} x {height}); {need}"
        )
    if x1 - x0 < min_size or y1 - y0 < min_size:
        raise ValueError(
            f"The parameter `{name}` = {found} is {x1 - x0} x {y1 - y0} pixels; at least "
            f"{min_size} x {min_size} is needed"
        )
    return found


def check_roi(roi, shape: tuple[int, int], name: str = "roi") -> tuple[int, int, int, int]:
    """:func:`check_box` of a region of interest (half-open ``(x0, y0, x1, y1)``, pixels)."""
    return check_box(roi, shape, name)
