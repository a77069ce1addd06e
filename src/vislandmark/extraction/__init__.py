"""Edge extraction (thesis chapter 4): log table, gradient, edge pick, contrast, edges."""

from .edges import Edges, extract_edges
from .logtable import LogTable

__all__ = ["Edges", "LogTable", "extract_edges"]
