"""Shared fixtures of the test suite: the thesis tables copied into tests/data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"


def read_thesis_csv(name: str) -> np.ndarray:
    """Rows of a CSV in tests/data (copied from the thesis's tables), comments skipped."""
    lines = [ln for ln in (DATA / name).read_text().splitlines() if ln and not ln.startswith("#")]
    return np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


@pytest.fixture(scope="session")
def appendix_c() -> dict[int, int]:
    rows = read_thesis_csv("appendix_c.csv")
    return {int(r): int(c) for r, c in rows}


@pytest.fixture(scope="session")
def table_4_1() -> np.ndarray:
    return read_thesis_csv("table_4_1.csv")
