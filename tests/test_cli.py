import json
import subprocess
import sys

import cv2
import pytest
from drawing import draw

from vislandmark.cli import main


@pytest.fixture(scope="module")
def outlet_png(tmp_path_factory):
    path = tmp_path_factory.mktemp("img") / "outlet.png"
    cv2.imwrite(str(path), draw("outlet", 3.0))
    return path


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_recognize_json_follows_the_contract(capsys, outlet_png):
    status, out, err = run(capsys, "recognize", str(outlet_png), "--json", "--target", "outlet")
    assert status == 0 and err == ""
    (line,) = out.strip().splitlines()
    obj = json.loads(line)
    assert set(obj) == {"image", "width", "height", "detections", "elapsed_ms"}
    assert (obj["image"], obj["width"], obj["height"]) == (str(outlet_png), 512, 480)
    (det,) = obj["detections"]
    assert set(det) == {"target", "center", "box", "extent", "lines", "alternative", "conflicts"}
    assert det["conflicts"] == []
    assert det["target"] == "outlet" and abs(det["center"][0] - 255.5) < 2
    x0, y0, x1, y1 = det["extent"]
    assert x0 <= det["center"][0] <= x1 and y0 <= det["center"][1] <= y1
    assert det["extent"][0] <= det["box"][0] and det["box"][2] <= det["extent"][2]
    assert det["alternative"] == 0
    assert set(det["lines"]) == {"horizontal", "vertical"} and obj["elapsed_ms"] > 0


def test_recognize_table_is_readable(capsys, outlet_png):
    status, out, _ = run(capsys, "recognize", str(outlet_png))
    assert status == 0
    assert "outlet" in out and "1 detection" in out and "lines h/v" in out


def test_recognize_target_file_and_colour_image(capsys, tmp_path, outlet_png):
    colour = tmp_path / "colour.jpg"
    cv2.imwrite(str(colour), cv2.cvtColor(draw("outlet", 3.0), cv2.COLOR_GRAY2BGR))
    target = tmp_path / "mine.yaml"
    target.write_text(
        (__import__("vislandmark")._resources.data_dir("targets") / "outlet.yaml").read_text()
    )
    status, out, _ = run(capsys, "recognize", str(colour), "--target", str(target), "--json")
    assert status == 0 and json.loads(out)["detections"][0]["target"] == "outlet"


def test_image_without_marks_is_processed_with_no_detection(capsys, tmp_path):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), draw([], 3.0))
    status, out, _ = run(capsys, "recognize", str(blank), "--json")
    assert status == 0 and json.loads(out)["detections"] == []


@pytest.mark.parametrize(
    "setup, argv, message",
    [
        (None, ["recognize", "{tmp}/missing.png"], "missing.png: no such file"),
        ("garbage", ["recognize", "{tmp}/bad.png"], "bad.png: not a readable image"),
        ("empty", ["recognize", "{tmp}/bad.png"], "bad.png: not a readable image"),
        (None, ["recognize", "{tmp}"], "is a directory"),
        (
            "target",
            ["recognize", "{img}", "--target", "{tmp}/t.yaml"],
            "t.yaml: horizontal: expected this key",
        ),
        (None, ["recognize", "{img}", "--target", "nosuch"], "no built-in target named"),
        (None, ["recognize", "{img}", "--table", "{tmp}/none.yaml"], "none.yaml: no such file"),
        (None, ["recognize", "{img}", "--threshold", "-3"], "--threshold must be in"),
        (None, ["recognize"], "required: IMAGE"),
        (None, ["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, outlet_png, setup, argv, message):
    if setup == "garbage":
        (tmp_path / "bad.png").write_bytes(b"not a png at all")
    elif setup == "empty":
        (tmp_path / "bad.png").write_bytes(b"")
    elif setup == "target":
        (tmp_path / "t.yaml").write_text("name: t\n")
    argv = [a.format(tmp=tmp_path, img=outlet_png) for a in argv]
    status = main(argv)
    _, err = capsys.readouterr()
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and message in err and "Traceback" not in err


def test_good_images_are_still_processed_after_a_bad_one(capsys, tmp_path, outlet_png):
    (tmp_path / "bad.png").write_bytes(b"junk")
    status, out, err = run(
        capsys, "recognize", str(tmp_path / "bad.png"), str(outlet_png), "--json"
    )
    assert status == 2 and "bad.png" in err
    assert json.loads(out)["image"] == str(outlet_png)


def test_targets_lists_the_builtins_and_the_schema(capsys):
    status, out, _ = run(capsys, "targets")
    assert status == 0 and "gray-squares-a" in out and "wang-two-bar" in out
    status, out, _ = run(capsys, "targets", "--schema")
    assert json.loads(out)["title"] == "vislandmark target information file"


def test_console_script_help_and_version():
    out = subprocess.run(
        [sys.executable, "-m", "vislandmark.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "recognize" in out and "targets" in out
    out = subprocess.run(
        [sys.executable, "-m", "vislandmark.cli", "--version"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert out.startswith("vislandmark ")


def test_calibrate_response_from_table_4_1_writes_a_loadable_table(capsys, tmp_path):
    from pathlib import Path

    from vislandmark import LogTable

    csv = Path(__file__).parent / "data" / "table_4_1.csv"
    out = tmp_path / "t.yaml"
    status, text, _ = run(capsys, "calibrate", "response", "--table", str(csv), "--out", str(out))
    assert status == 0 and "C = 147.98 log10(O) - 101.11" in text
    table = LogTable.load(out)
    thesis = LogTable.thesis()
    assert abs(table.values[100:].astype(int) - thesis.values[100:]).max() <= 4


def test_calibrate_intrinsics_on_the_chessboard_photos(capsys, tmp_path):
    from pathlib import Path

    from vislandmark import Camera

    photos = sorted(str(p) for p in (Path(__file__).parent / "data").glob("left0*.jpg"))
    out = tmp_path / "cam.yaml"
    status, text, _ = run(capsys, "calibrate", "intrinsics", *photos, "--out", str(out))
    assert status == 0 and "RMS reprojection error" in text
    camera = Camera.load(out)
    assert camera.rms < 0.5 and 500 < camera.fx < 530


@pytest.mark.parametrize(
    "argv, message",
    [
        (["calibrate", "response"], "IMAGE: give the series"),
        (["calibrate", "response", "x.png"], "--apertures: give"),
        (["calibrate", "response", "--table", "{tmp}/none.csv"], "none.csv"),
        (["calibrate", "intrinsics", "{tmp}/none.png"], "none.png"),
        (["calibrate", "intrinsics", "x.png", "--board", "9by6"], "--board"),
    ],
)
def test_calibrate_bad_input_exits_2(capsys, tmp_path, argv, message):
    status, _, err = run(capsys, *[a.format(tmp=tmp_path) for a in argv])
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1


def test_an_output_folder_that_cannot_be_made_names_its_option(capsys, tmp_path, outlet_png):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    status, _, err = run(capsys, "recognize", str(outlet_png), "--overlay", str(blocker / "d"))
    assert status == 2 and "--overlay" in err and "cannot create the folder" in err
    status, _, err = run(capsys, "demo", "-o", str(blocker / "d"))
    assert status == 2 and err.startswith("vislandmark: error: -o/--out")


def test_an_empty_target_file_is_named_and_called_empty(capsys, tmp_path, outlet_png):
    empty = tmp_path / "empty.yaml"
    empty.write_text("# a target, some day\n")
    status, out, err = run(capsys, "recognize", str(outlet_png), "--target", str(empty))
    assert status == 2 and out == ""
    assert err.startswith(f"vislandmark: error: {empty}: the file is empty")
    assert err.count("\n") == 1 and "NoneType" not in err
