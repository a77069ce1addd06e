"""The first run after installing says on stderr that it compiles the kernels, and how long."""

import time

from vislandmark import _engine


def test_a_slow_load_is_announced_with_its_duration(monkeypatch, capsys):
    monkeypatch.setattr(_engine, "COMPILE_NOTICE_AFTER", 0.02)

    def slow():
        time.sleep(0.2)

    _engine.warm_up("numba", slow)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("vislandmark: compiling the kernels, once after installing")
    seconds = float(lines[1].split(" in ")[1].split(" s")[0])
    assert 0.15 <= seconds < 5


def test_a_quick_load_says_nothing_and_runs_once(monkeypatch, capsys):
    calls = []

    def quick():
        calls.append(1)

    _engine.warm_up("numba", quick)
    _engine.warm_up("numba", quick)
    _engine.warm_up("numpy", lambda: calls.append("numpy"))
    assert calls == [1] and capsys.readouterr().err == ""


def test_a_failed_load_is_tried_again(monkeypatch):
    calls = []

    def fails():
        calls.append(1)
        raise RuntimeError("no")

    for _ in range(2):
        try:
            _engine.warm_up("numba", fails)
        except RuntimeError:
            pass
    assert calls == [1, 1]
