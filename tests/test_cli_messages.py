"""What a new user reads: one line per problem in the command line's own words (no OpenCV or
FFmpeg lines first, --box and --row named, the plot extra's install hint), values that look
like negative numbers, an --overlay file refused before the work, and locate on one image
without loading the kernels."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

import vislandmark
from vislandmark import synth
from vislandmark.cli import EXIT_BAD_INPUT, EXIT_OK, main

SRC = Path(vislandmark.__file__).parents[1]
"""The source the tests import, for the commands run in a fresh process."""


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """The demo's frame and its scene's map."""
    folder = tmp_path_factory.mktemp("lab")
    cv2.imwrite(str(folder / "frame.png"), synth.render_lab("lab").image)
    scene, _, _ = synth.lab_scene("lab")
    scene.mark_map().save(folder / "map.yaml")
    return folder / "frame.png", folder / "map.yaml"


def _run(*argv, cwd, env=None):
    """The command line in a fresh process: (status, stdout, stderr)."""
    environment = {**os.environ, "PYTHONPATH": str(SRC), **(env or {})}
    done = subprocess.run(
        [sys.executable, "-m", "vislandmark.cli", *argv],
        cwd=cwd,
        env=environment,
        capture_output=True,
        text=True,
        timeout=120,
    )
    return done.returncode, done.stdout, done.stderr


@pytest.mark.parametrize("content", [b"", b"not a video\n"], ids=["empty", "text"])
def test_a_bad_video_is_one_line_without_ffmpegs_or_opencvs(tmp_path, content):
    (tmp_path / "clip.mp4").write_bytes(content)
    status, _, err = _run("watch", "clip.mp4", cwd=tmp_path, env={"VISLANDMARK_ENGINE": "numpy"})
    assert status == EXIT_BAD_INPUT
    assert (
        err == "vislandmark: error: clip.mp4: not a readable video (unknown format, or corrupt)\n"
    )


def test_a_missing_camera_is_one_line_without_opencvs(tmp_path):
    status, _, err = _run(
        "watch", "/dev/video97", cwd=tmp_path, env={"VISLANDMARK_ENGINE": "numpy"}
    )
    assert status == EXIT_BAD_INPUT
    assert err.count("\n") == 1 and err.startswith("vislandmark: error: /dev/video97: "), err


def test_explain_plot_without_matplotlib_gives_the_install_hint(lab, tmp_path, monkeypatch, capsys):
    frame, _ = lab
    for name in ("matplotlib", "matplotlib.pyplot", "matplotlib.figure", "matplotlib.lines"):
        monkeypatch.setitem(sys.modules, name, None)
    argv = ["explain", str(frame), "--target", "outlet", "--plot", str(tmp_path / "w.png")]
    assert main(argv) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    assert captured.err == (
        "vislandmark: error: --plot needs matplotlib: pip install 'vislandmark[plot]'\n"
    )
    assert captured.out == ""  # refused before any image is explained


def test_a_box_outside_the_frame_is_named_as_the_option(lab, capsys):
    frame, _ = lab
    argv = ["explain", str(frame), "--target", "outlet", "--box", "500,400,600,500"]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("vislandmark: error: --box = (500, 400, 600, 500)"), err
    assert "parameter" not in err and err.count("\n") == 1


@pytest.mark.parametrize(("option", "value"), [("--row", "999"), ("--col", "600")])
def test_a_line_outside_the_frame_is_named_as_the_option(lab, capsys, option, value):
    frame, _ = lab
    assert main(["inspect", str(frame), option, value]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith(f"vislandmark: error: {option} must be in [0, "), err
    assert "parameter" not in err


def test_a_prior_with_a_negative_first_number_is_taken_as_its_value(lab, capsys):
    frame, mark_map = lab
    argv = ["locate", str(frame), "--map", str(mark_map), "--json"]
    assert main([*argv, "--prior", "-0.5,1,3"]) == EXIT_OK
    spaced = json.loads(capsys.readouterr().out)
    assert main([*argv, "--prior=-0.5,1,3"]) == EXIT_OK
    assert json.loads(capsys.readouterr().out) == spaced
    # a value that is no list of numbers is still an unknown option
    assert main([*argv, "--prior", "-x"]) == EXIT_BAD_INPUT
    assert "expected one argument" in capsys.readouterr().err


def test_an_overlay_that_is_a_file_is_refused_before_any_image(lab, tmp_path, capsys):
    frame, _ = lab
    target = tmp_path / "frame.png"
    target.write_bytes(b"an image already")
    assert main(["recognize", str(frame), str(frame), "--overlay", str(target)]) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"vislandmark: error: --overlay {target}: is a file; expected a folder\n"


@pytest.mark.pins_engine
def test_locate_of_one_image_does_not_load_the_kernels(lab, tmp_path):
    pytest.importorskip("numba")
    frame, mark_map = lab
    code = (
        "import sys, time\n"
        "from vislandmark.cli import main\n"
        "start = time.perf_counter()\n"
        f"status = main(['locate', {str(frame)!r}, '--map', {str(mark_map)!r}])\n"
        "print(status, 'numba' in sys.modules, time.perf_counter() - start, file=sys.stderr)\n"
    )
    environment = {k: v for k, v in os.environ.items() if k != "VISLANDMARK_ENGINE"}
    done = subprocess.run(
        [sys.executable, "-c", code],
        env={**environment, "PYTHONPATH": str(SRC)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    status, numba_loaded, _ = done.stderr.split()[-3:]
    assert status == "0" and numba_loaded == "False", done.stderr


def test_the_librarys_parameters_are_named_as_the_command_lines_options(lab, tmp_path, capsys):
    frame, _ = lab
    argv = ["teach", str(frame), "--box", "500,400,600,500", "--name", "x"]
    assert main([*argv, "-o", str(tmp_path / "x.yaml")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("vislandmark: error: --box = (500, 400, 600, 500) reaches outside"), err
    assert main(["recognize", str(frame), "--threshold", "999"]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err.startswith("vislandmark: error: --threshold must be in [0, ")
    argv = ["calibrate", "response", str(frame), str(frame), "--apertures", "1.4,2"]
    assert main(argv) == EXIT_BAD_INPUT
    assert capsys.readouterr().err.startswith("vislandmark: error: IMAGE has 2 images")
