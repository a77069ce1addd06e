"""vislandmark: recognise guide marks from brightness ratios across their edges.

The flow of one frame (DESIGN.md): :class:`LogTable` (log gray scale) -> :func:`extract_edges`
(gradient, one-pixel edges, contrast) -> matching and :class:`Recognizer` -> bearings and pose.
"""

from .edges import Edges, extract_edges
from .logtable import LogTable, to_gray

__version__ = "0.1.0"

__all__ = ["Edges", "LogTable", "extract_edges", "to_gray", "__version__"]
