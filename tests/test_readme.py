"""The README's examples of setting up a mark run as written, on the frame `vislandmark demo`
writes, and print what the README shows."""

import shlex
from pathlib import Path

from vislandmark.cli import main

README = Path(__file__).parent.parent / "README.md"


def setting_up_a_mark():
    """(command, the output line the README shows after it, or None) of each runnable line of
    the section *Setting up a mark*: those on the demo's frame."""
    text = README.read_text(encoding="utf-8")
    section = text.split("## Setting up a mark", 1)[1].split("\n## ", 1)[0]
    lines = [ln.split("  #")[0].strip() for ln in section.splitlines()]
    out = []
    for n, line in enumerate(lines):
        if line.startswith("vislandmark ") and "demo-out/" in line:
            after = lines[n + 1] if n + 1 < len(lines) else ""
            out.append((line, after if after.startswith("demo-out/") else None))
    return out


def test_the_readme_shows_runnable_examples():
    commands = [c for c, _ in setting_up_a_mark()]
    assert any(c.startswith("vislandmark teach demo-out/frame.png") for c in commands)
    assert sum(c.startswith("vislandmark explain demo-out/frame.png") for c in commands) >= 2


def test_the_readme_teach_and_explain_examples_run_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["demo"]) == 0
    assert (tmp_path / "demo-out" / "frame.png").is_file()
    capsys.readouterr()
    for command, shown in setting_up_a_mark():
        assert main(shlex.split(command)[1:]) == 0, command
        printed = capsys.readouterr().out
        if shown is not None:
            assert printed.splitlines()[0] == shown, command
    assert (tmp_path / "my-outlet.yaml").is_file()
