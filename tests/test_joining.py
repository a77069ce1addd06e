"""mapping.join: which placed marks are the known marks, by joint compatibility of two maps."""

from __future__ import annotations

import numpy as np
import pytest

from vislandmark.mapping import MarkEstimate, join
from vislandmark.pose import Mark, MarkMap

SPACING = 0.7
TARGET = "gray-squares-a"


def _placed(xs, heights=None, frames=None, shift=(0.0, 0.0), targets=None):
    """Placed marks at x along y = 4 (moved by ``shift``), each seen in its own frames."""
    out = []
    for j, x in enumerate(xs):
        out.append(
            MarkEstimate(
                f"N{j + 1}",
                TARGET if targets is None else targets[j],
                x + shift[0],
                4.0 + shift[1],
                None if heights is None else heights[j],
                np.eye(2) * 1e-4,
                None if heights is None else 0.01,
                0.5,
                tuple(range(10 * j, 10 * j + 8)) if frames is None else frames[j],
            )
        )
    return out


def _covariance(n, own=0.01, common=0.0, heights=False):
    """(x, y, height) per mark: an own std and a std shared by every mark's x and y (the start
    pose's error moves all of them together)."""
    cov = np.zeros((3 * n, 3 * n))
    for j in range(n):
        cov[3 * j : 3 * j + 2, 3 * j : 3 * j + 2] += np.eye(2) * own**2
        if heights:
            cov[3 * j + 2, 3 * j + 2] = 0.01**2
        for k in range(n):
            cov[3 * j : 3 * j + 2, 3 * k : 3 * k + 2] += np.eye(2) * common**2
    return cov


def _known(ids_x, heights=None):
    return MarkMap(
        tuple(
            Mark(f"Q{i}", TARGET, x, 4.0, None if heights is None else heights[i]) for i, x in ids_x
        )
    )


XS = [SPACING * i for i in range(8)]


def test_a_map_off_by_less_than_the_spacing_joins_its_known_marks():
    placed = _placed(XS, shift=(0.12, -0.05))
    known = _known([(3, XS[3]), (4, XS[4])])
    found = join(placed, _covariance(8, common=0.1), known)
    assert found.pairs == {"N4": "Q3", "N5": "Q4"} and found.ambiguous == ()


def test_identical_marks_within_the_start_uncertainty_are_ambiguous_not_guessed():
    placed = _placed(XS, shift=(0.12, 0.0))
    known = _known([(3, XS[3]), (4, XS[4])])
    found = join(placed, _covariance(8, common=0.5), known)
    assert found.pairs == {} and set(found.ambiguous) == {"Q3", "Q4"}


def test_heights_tell_repeated_marks_apart_where_positions_do_not():
    levels = [1.02, 1.10, 1.18, 1.02, 1.18, 1.10, 1.02, 1.10]
    placed = _placed(XS, heights=levels, shift=(0.3, 0.0))
    known = _known([(3, XS[3]), (4, XS[4])], heights=dict(enumerate(levels)))
    found = join(placed, _covariance(8, common=0.5, heights=True), known)
    assert found.pairs == {"N4": "Q3", "N5": "Q4"} and found.ambiguous == ()


@pytest.mark.parametrize("mirror", [1.0, -1.0])
def test_the_joining_mirrors_with_the_world(mirror):
    xs = [mirror * x for x in XS]
    placed = _placed(xs, shift=(mirror * 0.1, 0.0))
    known = _known([(3, xs[3]), (6, xs[6])])
    found = join(placed, _covariance(8, common=0.1), known)
    assert found.pairs == {"N4": "Q3", "N7": "Q6"}


def test_another_target_is_never_a_known_mark():
    targets = [TARGET] * 8
    targets[3] = "outlet"
    placed = _placed(XS, targets=targets)
    found = join(placed, _covariance(8, common=0.05), _known([(3, XS[3])]))
    assert found.pairs == {}


def test_one_mark_followed_twice_may_be_one_known_mark_but_two_seen_together_may_not():
    xs = [XS[3], XS[3] + 0.01]
    apart = _placed(xs, frames=[(1, 2, 3), (50, 51, 52)])
    together = _placed(xs, frames=[(1, 2, 3), (3, 4, 5)])
    known = _known([(3, XS[3])])
    assert join(apart, _covariance(2, common=0.05), known).pairs == {"N1": "Q3", "N2": "Q3"}
    found = join(together, _covariance(2, common=0.05), known)
    assert len(found.pairs) <= 1 and (found.pairs or found.ambiguous)
