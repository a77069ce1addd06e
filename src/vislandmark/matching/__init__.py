"""Identifier matching (thesis §5.1): the primary edge, then every edge by eq. 5-8.

Modules: ``bounds`` (the whole-pixel windows of eq. 5-8), ``criteria`` (the criteria, named:
:class:`Criterion`), ``match`` (:func:`match_identifiers`).
"""

from .criteria import CRITERIA, Criterion
from .match import (  # noqa: F401
    ALLOWANCE_FIELDS,
    COUNT_FIELDS,
    IdentifierTable,
    Matches,
    match_identifier,
    match_identifiers,
)

__all__ = [
    "CRITERIA",
    "Criterion",
    "IdentifierTable",
    "Matches",
    "match_identifier",
    "match_identifiers",
]
