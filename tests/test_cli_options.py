"""The commands' shared vocabulary: -o/--out, --progress, the recognition options, deprecated
spellings, the one error line with exit 2, and file names printed escaped."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import pytest
from drawing import draw

import vislandmark as vl
from vislandmark.cli import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, build_parser, main
from vislandmark.cli._options import display_name
from vislandmark.cli.demo import match_truth

DATA = Path(__file__).parent / "data"


def _subparsers(parser: argparse.ArgumentParser, prefix=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                subs = [a for a in child._actions if isinstance(a, argparse._SubParsersAction)]
                if subs:
                    yield from _subparsers(child, prefix + (name,))
                else:
                    yield prefix + (name,), child


COMMANDS = dict(_subparsers(build_parser()))


def _option(parser: argparse.ArgumentParser, flag: str):
    return next((a for a in parser._actions if flag in a.option_strings), None)


@pytest.fixture(scope="module")
def outlet_png(tmp_path_factory):
    path = tmp_path_factory.mktemp("img") / "outlet.png"
    cv2.imwrite(str(path), draw("outlet", 3.0))
    return path


def test_exit_codes_are_named():
    assert (EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED) == (0, 2, 130)


@pytest.mark.parametrize("words", sorted(COMMANDS), ids=" ".join)
def test_every_command_takes_dash_o_and_explains_every_option(words):
    parser = COMMANDS[words]
    out = _option(parser, "--out")
    assert out is not None and "-o" in out.option_strings, words
    for action in parser._actions:
        if action.option_strings and action.help != argparse.SUPPRESS:
            assert action.help, (words, action.option_strings)


def test_the_recognition_options_are_the_same_everywhere():
    seen = {}
    for words, parser in COMMANDS.items():
        if words == ("calibrate", "response"):
            continue  # its --table is the written reading table it builds a log table from
        for flag in ("--target", "--table", "--threshold", "--min-contrast"):
            action = _option(parser, flag)
            if action is not None:
                key = (action.type, action.default, action.help, action.metavar)
                assert seen.setdefault(flag, key) == key, (words, flag)
    assert set(seen) == {"--target", "--table", "--threshold", "--min-contrast"}
    assert "log levels" in seen["--threshold"][2] and "log levels" in seen["--min-contrast"][2]


def test_size_is_a_frame_size_and_plots_take_plot_size():
    for words, parser in COMMANDS.items():
        size = _option(parser, "--size")
        if size is not None and size.help != argparse.SUPPRESS:
            assert words == ("watch",) and "frame" in size.help
    assert _option(COMMANDS[("inspect",)], "--plot-size") is not None
    assert _option(COMMANDS[("targets",)], "--plot-size") is not None


@pytest.mark.parametrize("words", [("watch",), ("batch",)], ids=" ".join)
def test_progress_is_one_rule_for_watch_and_batch(words):
    parser = COMMANDS[words]
    base = {("watch",): ["x"], ("batch",): ["x", "-o", "y"]}[words]

    def progress(*flags):
        return build_parser().parse_args([*words, *base, *flags]).progress

    assert (progress(), progress("--progress"), progress("--no-progress")) == (None, True, False)
    assert "terminal" in _option(parser, "--progress").help


def test_watch_progress_draws_the_bar_on_stderr_only_when_asked(tmp_path, outlet_png, capsys):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(3):
        (folder / f"f{i}.png").write_bytes(outlet_png.read_bytes())
    assert main(["watch", str(folder), "--target", "outlet", "--progress"]) == 0
    with_bar = capsys.readouterr().err
    assert main(["watch", str(folder), "--target", "outlet", "--no-progress"]) == 0
    assert capsys.readouterr().err == "" and "3/3" in with_bar


def test_batch_output_is_a_deprecated_spelling_of_out(tmp_path, outlet_png, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.png").write_bytes(outlet_png.read_bytes())
    out = tmp_path / "r.jsonl"
    argv = ["batch", str(folder), "--output", str(out), "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert err == "vislandmark: warning: --output is deprecated; use -o/--out\n"
    assert json.loads(out.read_text())["detections"][0]["target"] == "outlet"
    assert main(["batch", str(folder), "--workers", "1"]) == 2
    assert capsys.readouterr().err == (
        "vislandmark: error: -o/--out: required, the JSON-lines file to write\n"
    )


def test_inspect_size_is_a_deprecated_spelling_of_plot_size(outlet_png, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    plot = tmp_path / "p.png"
    argv = ["inspect", str(outlet_png), "--row", "239", "--plot", str(plot), "--size", "300x200"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert err == "vislandmark: warning: --size is deprecated; use --plot-size\n"
    assert cv2.imread(str(plot)).shape[:2] == (200, 300)


@pytest.mark.parametrize("command", ["recognize", "locate"])
def test_dash_o_writes_the_printed_output_to_a_file(command, outlet_png, tmp_path, capsys):
    out = tmp_path / "out.jsonl"
    extra = ["--map", str(tmp_path / "map.yaml")] if command == "locate" else []
    if extra:
        (tmp_path / "map.yaml").write_text("marks:\n  - {id: a, target: outlet, x: 4, y: 0}\n")
    argv = [command, str(outlet_png), "--json", "--target", "outlet", "-o", str(out), *extra]
    assert main(argv) == 0
    assert capsys.readouterr().out == ""
    assert json.loads(out.read_text())["image"] == str(outlet_png)


def test_demo_writes_its_files_and_a_map_into_dash_o(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path / "d")]) == 0
    assert "pose from" in capsys.readouterr().out
    mark_map = vl.MarkMap.load(tmp_path / "d" / "map.yaml")
    assert mark_map == vl.synth.lab_scene("lab")[0].mark_map(mark_map.name, mark_map.description)


def test_match_truth_pairs_a_detection_with_the_nearest_feature_of_its_target():
    frame = vl.synth.render_lab("lab")
    result = vl.Recognizer(vl.builtin_targets()).recognize(frame.image)
    pairs = match_truth(result.detections, frame.truth)
    assert len(pairs) == len(result.detections) > 0
    for det, feature, mark in pairs:
        assert feature is not None and feature.target == det.target and feature in mark.features
        assert abs(feature.point[0] - det.center[0]) < 3
    fake = vl.recognition.Detection("no-such", (1.0, 1.0), (0, 0, 2, 2), {"horizontal": 1})
    assert match_truth([fake], frame.truth) == [(fake, None, None)]


def _bad_inputs(tmp: Path, img: Path):
    (tmp / "junk.png").write_bytes(b"junk")
    (tmp / "t.yaml").write_text("name: t\n")
    (tmp / "map.yaml").write_text("marks:\n  - {id: a, target: outlet, x: 4, y: 0}\n")
    blocked = tmp / "file"
    blocked.write_text("x")
    csv = str(DATA / "table_4_1.csv")
    return [
        (["demo", "-o", str(blocked / "d")], "-o/--out"),
        (["demo", "--seed", "x"], "--seed"),
        (["recognize", str(tmp / "junk.png")], "junk.png: not a readable image"),
        (["recognize", str(img), "--target", str(tmp / "t.yaml")], "t.yaml"),
        (["recognize", str(img), "-o", str(blocked / "o")], "-o/--out"),
        (["locate", str(img), "--map", str(tmp / "none.yaml")], "none.yaml"),
        (["locate", str(img), "--map", str(tmp / "map.yaml"), "--prior", "1,nan,3"], "--prior"),
        (["targets", "--show", "nosuch"], "no built-in target named"),
        (["targets", "--plot", "x.png"], "--plot goes with --show"),
        (["targets", "--show", "outlet", "--plot-size", "5x5"], "--plot-size"),
        (["inspect", str(img), "--row", "9999"], "row"),
        (["inspect", str(tmp / "junk.png"), "--row", "1"], "junk.png"),
        (["teach", str(img), "--box", "a,b,c,d", "--name", "x"], "--box"),
        (["teach", str(img), "--box", "0,0,2,2", "--name", "x"], "box"),
        (["calibrate", "response", "--table", str(tmp / "t.yaml")], "t.yaml: missing column"),
        (["calibrate", "response", "a.png", "--apertures", "1,x"], "--apertures"),
        (["calibrate", "response", "a.png", "b.png", "--apertures", "1,2"], "a.png"),
        (["calibrate", "response", "--table", csv, "--area", "1,2,3,4"], "--table"),
        (["calibrate", "intrinsics", str(img), "--board", "1x1"], "--board"),
        (["calibrate", "intrinsics", str(img), str(img), str(img)], "board"),
        (["watch", str(img), "--size", "0x0"], "--size"),
        (["watch", str(tmp / "none.avi")], "none.avi"),
        (["batch", str(tmp / "nowhere"), "-o", str(tmp / "o.jsonl")], "nowhere"),
        (["batch", str(tmp), "-o", str(tmp / "o.jsonl"), "--workers", "0"], "--workers"),
    ]


def test_every_bad_input_is_one_error_line_and_exit_2(tmp_path, outlet_png, capsys):
    for argv, message in _bad_inputs(tmp_path, outlet_png):
        status = main(argv)
        captured = capsys.readouterr()
        assert status == EXIT_BAD_INPUT, (argv, captured.err)
        lines = captured.err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("vislandmark: error: "), (argv, lines)
        assert message in lines[0] and "Traceback" not in captured.err, (argv, lines)


def test_ctrl_c_exits_130_with_one_line(monkeypatch, outlet_png, capsys):
    def interrupt(self, frame):
        raise KeyboardInterrupt

    monkeypatch.setattr(vl.Recognizer, "recognize", interrupt)
    assert main(["recognize", str(outlet_png)]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "vislandmark: interrupted\n"


def test_display_name_escapes_what_would_move_the_cursor():
    assert display_name("plain/ünï.png") == "plain/ünï.png"
    assert display_name("a\x1b[2Jb\r\n.png") == "a\\x1b[2Jb\\r\\n.png"
    assert display_name(Path("x\x07")) == "x\\x07"


def test_a_file_name_with_control_characters_is_printed_escaped(tmp_path, outlet_png, capsys):
    evil = tmp_path / "clear\x1b[2J\rme.png"
    evil.write_bytes(outlet_png.read_bytes())
    missing = tmp_path / "gone\x1b[2J.png"
    assert main(["recognize", str(evil), str(missing)]) == EXIT_BAD_INPUT
    out, err = capsys.readouterr()
    assert "\x1b" not in out + err and "\r" not in out + err
    assert "clear\\x1b[2J\\rme.png  (512 x 480" in out
    assert err == f"vislandmark: error: {tmp_path}/gone\\x1b[2J.png: no such file\n"
    status = main(["recognize", str(evil), "--json"])
    out = capsys.readouterr().out
    assert status == 0 and "\x1b" not in out and json.loads(out)["image"] == str(evil)


def test_a_camera_file_gives_the_recognizer_its_pixels_aspect(tmp_path):
    import argparse

    from vislandmark.cli._options import recognizer_from
    from vislandmark.recognition.decision import THESIS_PIXEL_ASPECT

    args = argparse.Namespace(target=None, table=None, threshold=40, min_contrast=20)
    assert recognizer_from(args).pixel_aspect == THESIS_PIXEL_ASPECT
    square = vl.Camera(512, 480, 900.0, 900.0, 255.5, 239.5)
    assert recognizer_from(args, square).pixel_aspect == 1.0
