"""Compiled code that the kernels of more than one stage call (Numba, the ``fast`` extra).

Imported only by the stage packages' ``_kernels`` modules, which load through
:func:`vislandmark._engine.kernels`; ``import vislandmark`` does not import it.
"""

from __future__ import annotations

from ._engine import jit


@jit
def first_at(pos, start, stop, value):
    """The first index in [start, stop) whose sorted ``pos`` is >= value (stop if none)."""
    while start < stop:
        middle = (start + stop) // 2
        if pos[middle] < value:
            start = middle + 1
        else:
            stop = middle
    return start
