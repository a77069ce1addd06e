"""Identifier matching (thesis §5.1): the primary edge, then every edge by eq. 5-8."""

from .match import (  # noqa: F401
    ALLOWANCE_FIELDS,
    COUNT_FIELDS,
    IdentifierTable,
    Matches,
    match_identifier,
    match_identifiers,
)

__all__ = ["IdentifierTable", "Matches", "match_identifier", "match_identifiers"]
