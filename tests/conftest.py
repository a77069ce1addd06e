"""Shared fixtures of the test suite: the thesis tables copied into tests/data, and the engine.

``pytest --engine numpy`` (or ``numba``) runs every test whose code does not choose an engine
with that engine, by setting ``VISLANDMARK_ENGINE`` for the session (subprocesses inherit it).
A test that checks what ``engine="auto"`` itself does is marked ``pins_engine``; the variable is
cleared for it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from vislandmark._engine import ENGINES, ENVIRONMENT

DATA = Path(__file__).parent / "data"


def pytest_addoption(parser):
    parser.addoption(
        "--engine",
        choices=ENGINES,
        default=None,
        help=f"the engine of every test that does not choose one (sets {ENVIRONMENT})",
    )


def pytest_configure(config):
    engine = config.getoption("--engine")
    if engine is not None:
        os.environ[ENVIRONMENT] = engine
    config.addinivalue_line(
        "markers", f"pins_engine: the test checks engine='auto' itself; {ENVIRONMENT} is cleared"
    )


def pytest_report_header(config):
    return f"engine: {ENVIRONMENT}={os.environ.get(ENVIRONMENT, '') or '(unset: auto)'}"


@pytest.fixture(autouse=True)
def _engine_environment(request, monkeypatch):
    if request.node.get_closest_marker("pins_engine") is not None:
        monkeypatch.delenv(ENVIRONMENT, raising=False)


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
