"""Teaching identifiers from examples, and the operator's views (thesis §5.2, Fig. 5.3, 6.1)."""

import numpy as np
import pytest
import yaml
from drawing import draw

import vislandmark as vl
from vislandmark import synth
from vislandmark.cli import main
from vislandmark.targets import load_target, parse_target, target_yaml
from vislandmark.teach import dim_frame, scaled_frame, teach_target
from vislandmark.viz import analyse_line, format_line, format_target

# marks (with their roll) over the distances at which their details are resolved, up to 5 m
MARKS = {
    ("gray-squares", 0.0): (1.0, 5.0),
    ("gray-squares", -90.0): (1.0, 5.0),
    ("outlet", 0.0): (1.0, 5.0),
    ("switch-plate", 0.0): (1.0, 4.0),
    ("machine-label", 0.0): (1.0, 4.0),
    ("wang-two-bar", 0.0): (1.0, 3.5),
}


def example(mark, roll, distance=3.0):
    frame = synth.render_mark(mark, distance, roll=roll)
    x0, y0, x1, y1 = frame.truth[0].box
    return frame.image, (int(x0) - 3, int(y0) - 3, int(x1) + 4, int(y1) + 4)


@pytest.mark.parametrize("mark, roll", sorted(MARKS))
def test_taught_target_is_found_over_distance_and_light_and_nowhere_else(mark, roll):
    image, box = example(mark, roll)
    taught = teach_target(image, box, f"taught-{mark}")
    target = parse_target(yaml.safe_load(target_yaml(taught)), source="taught")
    recognizer = vl.Recognizer([target])
    near, far = MARKS[(mark, roll)]
    trials = [(d, light) for d in np.linspace(near, far, 8) for light in (0.3, 0.6, 1.0)]
    found = 0
    for i, (distance, light) in enumerate(trials):
        frame = synth.render_mark(mark, float(distance), roll=roll, illumination=light, seed=i)
        dets = recognizer.recognize(frame.image).detections
        centre = frame.truth[0].center
        found += any(
            abs(d.center[0] - centre[0]) < 0.6 * (frame.truth[0].box[2] - frame.truth[0].box[0])
            for d in dets
        )
    assert found >= 0.95 * len(trials), f"{mark}: {found}/{len(trials)}"
    for other in {m for m, _ in MARKS} - {mark}:
        assert recognizer.recognize(synth.render_mark(other, 3.0).image).detections == []
    for seed in range(2):
        assert recognizer.recognize(synth.render_lab("clutter", seed=seed).image).detections == []


def test_taught_file_validates_and_has_a_vertical_identifier(tmp_path):
    image, box = example("outlet", 0.0)
    taught = teach_target(image, box, "my-outlet")
    path = tmp_path / "my-outlet.yaml"
    path.write_text(target_yaml(taught))
    loaded = load_target(path)
    assert loaded.name == "my-outlet" and len(loaded.horizontal[0].edges) == 4
    assert loaded.vertical and loaded.vertical[0].margin >= 0.5
    primary = loaded.horizontal[0].edges[0]
    assert primary.contrast[0] < 148 < primary.contrast[1]  # plate -> plug, ~148 levels


@pytest.mark.parametrize(
    "box, match",
    [
        ((-5, 0, 40, 40), r"`box` = \(-5, 0, 40, 40\) reaches outside the frame \(\d+ x \d+\)"),
        ((0, 0, 600, 40), r"reaches outside .*; need 0 <= x0 < x1 <= "),
        ((10, 10, 15, 60), "is 5 x 50 pixels; at least 9 x 9"),
        ((20, 20, 10, 60), r"has no pixels \(x1 <= x0 or y1 <= y0\)"),
        ((0, 0, 40, 40), "no edge sequence repeats"),
        ("a,b", "`box` must be four integers"),
        ((0, 0, 40.5, 40), "`box` must be four integers"),
    ],
)
def test_bad_boxes_are_refused(box, match):
    image = draw([], 3.0)
    with pytest.raises((TypeError, ValueError), match=match):
        teach_target(image, box, "x")


@pytest.mark.parametrize("name", ["", "  ", "a\x00b", "line\nbreak"])
def test_names_that_no_target_file_could_hold_are_refused(name):
    image = draw([], 3.0)
    with pytest.raises(ValueError, match="non-empty string of printable characters"):
        teach_target(image, (0, 0, 40, 40), name)


def test_teach_command_writes_a_file_and_reports_variants(tmp_path, capsys):
    image, box = example("switch-plate", 0.0)
    path = tmp_path / "switch.png"
    import cv2

    cv2.imwrite(str(path), image)
    out = tmp_path / "sw.yaml"
    status = main(
        ["teach", str(path), "--box", ",".join(map(str, box)), "--name", "sw", "-o", str(out)]
    )
    text = capsys.readouterr().out
    assert status == 0 and out.exists() and "example 1" in text and "light x0.3" in text
    assert text.splitlines()[2].split()[:3] == ["example", "1", "1"]
    assert "1/1" in text.splitlines()[2]
    status = main(
        [
            "teach",
            str(path),
            "--box",
            ",".join(map(str, box)),
            "--name",
            "sw",
            "--alternative",
            str(out),
        ]
    )
    assert status == 0 and len(load_target(out).horizontal) == 2
    assert main(["teach", str(path), "--box", "1,2,3", "--name", "x"]) == 2
    err = capsys.readouterr().err
    assert "--box '1,2,3'" in err and "four integers" in err


def test_dim_frame_shifts_log_levels_by_the_light_ratio():
    table = vl.LogTable.thesis()
    frame = np.array([[60, 120, 200, 250]], np.uint8)
    log = table.apply(frame).astype(int)
    dimmed = table.apply(dim_frame(frame, table, 0.5)).astype(int)
    assert np.all(np.abs((log - dimmed) - 148 * np.log10(2)) <= 2)
    assert scaled_frame(frame, 2.0).shape == (2, 8)


def test_inspect_lists_the_thesis_numbers_of_a_hand_made_line(tmp_path, capsys):
    values = [50] * 12 + [52, 60, 80, 110, 140, 150, 158, 160] + [160] * 12
    line = np.array([values] * 3, np.uint8)
    table = vl.LogTable(np.arange(256, dtype=np.uint8))  # identity: readings are log levels
    analysis = analyse_line(line, 1, table=table)
    text = format_line(analysis)
    assert "1 edges" in text
    row = text.splitlines()[2].split()
    assert row == ["1", "14", "rising", "154.0", "50.0", "104.0", "102.0"]

    import cv2

    path = tmp_path / "line.png"
    cv2.imwrite(str(path), np.tile(np.array(values, np.uint8), (20, 1)))
    status = main(["inspect", str(path), "--row", "5", "--from", "5", "--to", "30"])
    out = capsys.readouterr().out
    assert status == 0 and "row 5, pixels 5..29: 1 edges" in out and "rising" in out


def test_inspect_refuses_bad_lines(tmp_path, capsys):
    import cv2

    path = tmp_path / "img.png"
    cv2.imwrite(str(path), np.zeros((20, 30), np.uint8))
    assert main(["inspect", str(path), "--row", "20"]) == 2
    assert "--row must be in [0, 19]" in capsys.readouterr().err
    assert main(["inspect", str(path), "--col", "3", "--from", "10", "--to", "5"]) == 2
    assert "--from 10 --to 5" in capsys.readouterr().err


def test_plots_are_pngs_of_the_size_asked(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    import cv2

    frame = draw("outlet", 3.0)
    path = tmp_path / "f.png"
    cv2.imwrite(str(path), frame)
    plot = tmp_path / "line.png"
    assert (
        main(["inspect", str(path), "--row", "239", "--plot", str(plot), "--size", "640x480"]) == 0
    )
    assert cv2.imread(str(plot)).shape[:2] == (480, 640)
    assert main(["inspect", str(path), "--col", "255", "--plot", str(plot)]) == 0
    assert cv2.imread(str(plot)).shape[:2] == (600, 900)
    target_plot = tmp_path / "t.png"
    assert main(["targets", "--show", "switch-plate", "--plot", str(target_plot)]) == 0
    assert cv2.imread(str(target_plot)).shape[:2] == (500, 900)


def test_targets_show_lists_every_edge(capsys):
    assert main(["targets", "--show", "outlet"]) == 0
    out = capsys.readouterr().out
    assert "primary" in out and "l/l1 3.1..4.8 ±3 px" in out and "vertical" in out
    text = format_target(vl.builtin_target("switch-plate"))
    assert "horizontal[2]" in text


def test_recognize_overlay_writes_images(tmp_path, capsys):
    import cv2

    path = tmp_path / "o.png"
    cv2.imwrite(str(path), draw("outlet", 3.0))
    assert main(["recognize", str(path), "--overlay", str(tmp_path / "ov")]) == 0
    overlay = cv2.imread(str(tmp_path / "ov" / "o.overlay.png"))
    assert overlay.shape == (480, 512, 3)
    assert (overlay[:, :, 0] != overlay[:, :, 2]).any()  # coloured boxes drawn
    for folder in ("A", "B"):
        (tmp_path / folder).mkdir()
        cv2.imwrite(str(tmp_path / folder / "frame.png"), draw("outlet", 3.0))
    frames = [str(tmp_path / f / "frame.png") for f in ("A", "B")]
    assert main(["recognize", *frames, "--overlay", str(tmp_path / "ov2")]) == 0
    written = sorted(p.name for p in (tmp_path / "ov2").iterdir())
    assert written == ["A_frame.overlay.png", "B_frame.overlay.png"]
