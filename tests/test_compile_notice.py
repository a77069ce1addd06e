"""The first run after installing says on stderr that it compiles the kernels, and how long;
later runs say nothing and load each kernel as it is first called."""

import subprocess
import sys

import pytest

from vislandmark import _engine

needs_numba = pytest.mark.skipif(not _engine.available(), reason="needs the fast extra (Numba)")


def _kernel(name: str):
    """A fresh kernel of this package's (its module's name), which Numba compiles at its
    first call of each argument type."""
    import numba

    def add_one(x):
        return x + 1

    add_one.__module__ = f"vislandmark.{name}"
    return numba.njit(add_one)


@needs_numba
def test_a_compile_is_announced_and_every_kernel_compiled_with_the_duration(capsys):
    kernel = _kernel("notice_compiled")
    calls = []

    def load():
        calls.append(kernel(2.5))

    _engine.warm_up("numba", lambda: kernel(1), load)
    lines = capsys.readouterr().err.splitlines()
    assert calls == [3.5]
    assert len(lines) == 2, lines
    assert lines[0].startswith("vislandmark: compiling the kernels, once after installing")
    seconds = float(lines[1].split(" in ")[1].split(" s")[0])
    assert 0.0 < seconds < 60


@needs_numba
def test_kernels_from_the_cache_are_not_all_loaded_and_nothing_is_said(capsys):
    kernel = _kernel("notice_cached")
    kernel(1)  # compiled before: what a cache gives
    capsys.readouterr()
    calls = []
    _engine.warm_up("numba", lambda: kernel(2), lambda: calls.append("all"))
    _engine.warm_up("numpy", lambda: calls.append("probe"), lambda: calls.append("numpy"))
    assert calls == [] and capsys.readouterr().err == ""


def test_a_failed_load_is_tried_again():
    calls = []

    def fails():
        calls.append(1)
        raise RuntimeError("no")

    for _ in range(2):
        with pytest.raises(RuntimeError):
            _engine.warm_up("numba", fails, fails)
    assert calls == [1, 1]


@needs_numba
def test_a_recognizer_loads_only_the_kernels_a_frame_calls_and_says_nothing_when_cached():
    warm = (
        "import numpy as np, vislandmark as vl\n"
        "vl.Recognizer(vl.builtin_targets(), engine='numba').recognize(np.zeros((48, 64), 'u1'))\n"
    )
    subprocess.run([sys.executable, "-c", warm], check=True, capture_output=True)
    code = (
        "import numpy as np, vislandmark as vl\n"
        "from vislandmark.recognition import _kernels as k\n"
        "rec = vl.Recognizer(vl.builtin_targets(), engine='numba')\n"
        "print(len(k.refine.signatures), len(k.clusters.signatures))\n"
        "frame = vl.synth.render_lab('lab').image\n"
        "rec.recognize(frame)\n"
        "print(len(k.refine.signatures), len(k.clusters.signatures))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.split() == ["0", "0", "1", "1"]
    assert out.stderr == ""


def test_a_small_job_runs_on_numpy_unless_an_engine_is_chosen(monkeypatch):
    monkeypatch.delenv(_engine.ENVIRONMENT, raising=False)
    few = _engine.KERNELS_PAY_AFTER - 1
    assert _engine.engine_for(few) == "numpy"
    assert _engine.engine_for(_engine.KERNELS_PAY_AFTER) == "auto"
    assert _engine.engine_for(None) == "auto"
    assert _engine.engine_for(1, "numba") == "numba"
    monkeypatch.setenv(_engine.ENVIRONMENT, "numba")
    assert _engine.engine_for(1) == "auto"
