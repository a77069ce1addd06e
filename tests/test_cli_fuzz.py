"""The command line under fuzzed arguments: exit status 0 or 2, one-line errors, no traceback.

Each argument list is built from a subcommand's real options (read from the parser) with values
and positional arguments drawn from junk and from files that do or do not exist: good and
corrupt images, a directory, good, malformed and explosive YAML files. The commands run in a
scratch folder so whatever they write stays there. Two options are left out: ``batch --dask``
(it would wait for a scheduler) and ``batch --workers`` (always 1, so no process pool starts).
Set ``VISLANDMARK_FUZZ_EXAMPLES`` for a longer hunt than the suite's 12 examples a command.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
from pathlib import Path

import cv2
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark import _resources
from vislandmark.cli import build_parser, main
from vislandmark.cli.teach import EXIT_POOR

DATA = Path(__file__).parent / "data"
LEFT_OUT = {"--dask", "--workers", "--help", "-h", "--version"}
JUNK = [
    "",
    "-",
    "--",
    "0",
    "-1",
    "3",
    "99999999999999999999",
    "1e309",
    "nan",
    "-inf",
    "0.5",
    "x",
    "0,0,9,9",
    "100,100,300,300",
    "1,2,3",
    "512x480",
    "0x0",
    "1.4,2,2.8",
    "ünïcødé",
    "a\x00b",
    "outlet",
    "no-such-target",
    "*.png",
]
FILES = [
    "good.png",
    "colour.jpg",
    "corrupt.png",
    "truncated.jpg",
    "missing.png",
    "folder",
    "target.yaml",
    "bad-target.yaml",
    "bomb.yaml",
    "table.yaml",
    "map.yaml",
    "camera.yaml",
    "missing.yaml",
    "table_4_1.csv",
]


def _commands(parser: argparse.ArgumentParser, prefix=()) -> dict[tuple[str, ...], list]:
    """Every (sub)command's words -> its optional actions, read from the parser."""
    found = {}
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    options = [
        a
        for a in parser._actions
        if a.option_strings and not isinstance(a, (argparse._HelpAction, argparse._VersionAction))
    ]
    if prefix:
        found[prefix] = [a for a in options if not set(a.option_strings) & LEFT_OUT]
    for sub in subs:
        for name, child in sub.choices.items():
            found.update(_commands(child, prefix + (name,)))
    return found


COMMANDS = _commands(build_parser())


@pytest.fixture(scope="module")
def lab_frame():
    return vl.synth.render_lab("lab").image


@pytest.fixture
def scratch(tmp_path, lab_frame):
    """A fresh folder of the files each test starts from (commands may overwrite them)."""
    folder = tmp_path
    frame = lab_frame
    cv2.imwrite(str(folder / "good.png"), frame)
    cv2.imwrite(str(folder / "colour.jpg"), cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    (folder / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)
    (folder / "truncated.jpg").write_bytes((DATA / "left01.jpg").read_bytes()[:300])
    (folder / "folder").mkdir()
    targets = Path(_resources.data_dir("targets"))
    shutil.copy(targets / "outlet.yaml", folder / "target.yaml")
    (folder / "bad-target.yaml").write_text("name: x\nhorizontal:\n  edges: [1, 2]\n")
    bomb = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    bomb += [
        f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}" if i > 1 else "*a"] * 9) + "]"
        for i in range(1, 10)
    ]
    (folder / "bomb.yaml").write_text("\n".join(bomb) + "\nname: *a9\n")
    shutil.copy(
        Path(_resources.data_dir("calibration")) / "pulnix-tm450-matrox.yaml", folder / "table.yaml"
    )
    (folder / "map.yaml").write_text(
        "marks:\n  - {id: a, target: outlet, x: 4.0, y: 0.0}\n"
        "  - {id: b, target: wang-two-bar, x: 4.0, y: 1.0}\n"
        "  - {id: c, target: switch-plate, x: 4.0, y: -1.0}\n"
    )
    (folder / "camera.yaml").write_text(
        "width: 512\nheight: 480\nfx: 930\nfy: 1160\ncx: 255.5\ncy: 239.5\ndistortion: []\n"
    )
    shutil.copy(DATA / "table_4_1.csv", folder / "table_4_1.csv")
    return folder


TOKENS = st.sampled_from(FILES + JUNK)
NUMBERS = {
    int: ["0", "1", "2", "40", "254", "255", "-1", "99999999999999999999"],
    float: ["0", "0.5", "20", "45", "255", "-1", "nan", "inf", "1e309"],
}
BASES = {
    ("batch",): [".", "-o", "out.jsonl"],
    ("calibrate", "intrinsics"): ["good.png", "colour.jpg", "good.png"],
    ("calibrate", "response"): ["--table", "table_4_1.csv"],
    ("inspect",): ["good.png", "--row", "200"],
    ("locate",): ["good.png", "--map", "map.yaml"],
    ("recognize",): ["good.png", "colour.jpg"],
    ("teach",): ["good.png", "--box", "160,180,190,230", "--name", "taught"],
    ("watch",): ["good.png"],
}
"""An argument list that parses, for each command that needs some; fuzzed options follow it."""


@st.composite
def argv_for(draw, words: tuple[str, ...]):
    actions = COMMANDS[words]
    base = BASES.get(words, [])
    argv = list(words) + (base if draw(st.booleans()) else draw(st.lists(TOKENS, max_size=3)))
    for action in draw(st.lists(st.sampled_from(actions), max_size=4)) if actions else ():
        argv.append(draw(st.sampled_from(action.option_strings)))
        if action.nargs != 0:
            fitting = [str(v) for v in action.choices or ()] or NUMBERS.get(action.type, [])
            pool = fitting if fitting and draw(st.booleans()) else FILES + JUNK
            argv.append(draw(st.sampled_from(pool)))
    if draw(st.integers(0, 3)) == 0:
        argv += draw(st.lists(TOKENS, max_size=2))
    if words == ("batch",):
        argv += ["--workers", "1"]
    return argv


def _check(argv, status, captured) -> None:
    # teach also exits EXIT_POOR, as its --help says, when the taught target misses its own
    # example (fuzzed thresholds do that), saying why on stderr.
    poor = (EXIT_POOR,) if argv[:1] == ["teach"] else ()
    assert status in (0, 2, *poor), (argv, status, captured.err)
    assert "Traceback" not in captured.err, (argv, captured.err)
    assert "Traceback" not in captured.out, (argv, captured.out)
    if status != 0:
        assert captured.err.strip(), argv
        assert "vislandmark: error:" in captured.err, (argv, captured.err)


FUZZ = settings(
    max_examples=int(os.environ.get("VISLANDMARK_FUZZ_EXAMPLES", "12")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.mark.parametrize("words", sorted(COMMANDS), ids=" ".join)
def test_a_command_under_fuzzed_arguments_exits_0_or_2_without_a_traceback(
    words, scratch, monkeypatch, capsys
):
    monkeypatch.chdir(scratch)

    @FUZZ
    @given(argv=argv_for(words))
    def run(argv):
        status = main(argv)
        _check(argv, status, capsys.readouterr())

    run()


@FUZZ
@given(argv=st.lists(st.sampled_from(JUNK + FILES + ["--json", "-x", "--target"]), max_size=4))
def test_junk_without_a_command_exits_0_or_2(argv, capsys):
    status = main(argv)
    _check(argv, status, capsys.readouterr())


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["recognize", "good.png", "--target", "target.yaml", "--target", "outlet"],
            r"--target outlet: target name 'outlet' is also given by --target target.yaml",
        ),
        (["recognize", "good.png", "--target", "bomb.yaml"], "bomb.yaml: expands to more than"),
        (["recognize", "folder"], "folder: is a directory"),
        (["recognize", "truncated.jpg"], "truncated.jpg: not a readable image"),
        (["recognize", "a\x00b"], r"a\\x00b: no such file"),
        (["watch", "99999999999999999999"], "a device index must be from 0 to 4095"),
        (["recognize", "good.png", "--threshold", "999"], "--threshold must be in"),
    ],
)
def test_bad_input_is_one_line_on_stderr_and_status_2(argv, message, scratch, monkeypatch, capsys):
    monkeypatch.chdir(scratch)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    assert re.search(message, err), err


def test_two_targets_files_with_one_name_are_refused(scratch, monkeypatch, capsys):
    monkeypatch.chdir(scratch)
    shutil.copy("target.yaml", "copy.yaml")
    assert main(["recognize", "good.png", "--target", "target.yaml", "--target", "copy.yaml"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "vislandmark: error: --target copy.yaml: target name 'outlet' is also given by "
        "--target target.yaml; each target needs its own name\n"
    )
