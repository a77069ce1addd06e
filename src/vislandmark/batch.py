"""Recognising a folder or a bag into a JSON-lines file: the names of
:mod:`vislandmark.apps.batch`, also reachable here."""

from .apps.batch import RecognizerSpec, pool_size, run_batch

__all__ = ["RecognizerSpec", "pool_size", "run_batch"]
