"""Figures an operator reads without help: labels inside and apart, visible truth, no backend
change."""

import subprocess
import sys

import numpy as np
import pytest

from vislandmark.recognition.decision import Detection
from vislandmark.recognition.recognizer import Recognition
from vislandmark.viz import draw_detections
from vislandmark.viz.overlays import _truth_mark


def _detection(name, box):
    centre = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
    return Detection(name, box, centre, {"horizontal": 5, "vertical": 0})


def test_labels_stay_inside_the_image_and_do_not_overlap():
    frame = np.full((120, 160), 128, np.uint8)
    # two marks side by side at the top edge, one at the bottom-right corner
    dets = [
        _detection("left-mark", (2.0, 1.0, 30.0, 20.0)),
        _detection("right-mark", (8.0, 2.0, 40.0, 22.0)),
        _detection("corner-mark", (140.0, 100.0, 159.0, 119.0)),
    ]
    taken = []
    import vislandmark.viz.overlays as viz

    original = viz._label

    def spy(canvas, text, box, colour, places):
        original(canvas, text, box, colour, places)
        taken.append(places[-1])

    viz._label = spy
    try:
        draw_detections(frame, Recognition(dets, frame.shape, 0.0))
    finally:
        viz._label = original
    assert len(taken) == 3
    for x0, y0, x1, y1 in taken:
        assert 0 <= x0 < x1 <= 160 and 0 <= y0 < y1 <= 120
    for i, a in enumerate(taken):
        for b in taken[i + 1 :]:
            assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])


def test_truth_crosses_are_visible_on_white_and_black():
    for background in (0, 255):
        canvas = np.full((20, 20, 3), background, np.uint8)
        _truth_mark(canvas, (10, 10))
        values = canvas.reshape(-1, 3).sum(axis=1)
        assert (values == 0).any() and (values == 765).any()


def test_viz_leaves_the_backend_of_a_loaded_pyplot_alone(tmp_path):
    pytest.importorskip("matplotlib")
    code = (
        "import matplotlib\n"
        "matplotlib.use('svg')\n"
        "import matplotlib.pyplot as plt\n"
        "import numpy as np\n"
        "from vislandmark import viz, synth\n"
        "import vislandmark as vl\n"
        "f = synth.render_mark('outlet', 3.0).image\n"
        "viz.plot_line(f, 239)\n"
        f"viz.save_line_plot(viz.analyse_line(f, 239), {str(tmp_path / 'l.png')!r})\n"
        f"viz.plot_target(vl.builtin_target('outlet'), {str(tmp_path / 't.png')!r})\n"
        "print(matplotlib.get_backend())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().lower() == "svg"
    assert (tmp_path / "l.png").stat().st_size > 0 and (tmp_path / "t.png").stat().st_size > 0


def _legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_each_ratio_window_of_a_target_is_its_own_labelled_band():
    pytest.importorskip("matplotlib")
    from matplotlib.colors import to_rgba

    import vislandmark as vl
    from vislandmark.viz.plots import target_figure

    ax = target_figure(vl.builtin_target("outlet")).axes[0]  # edges 3 and 4: ratio windows
    bands = {p.get_label(): p for p in ax.patches if "ratio window" in p.get_label()}
    assert sorted(bands) == [
        "edge 3 ratio window: l/l1 3.1..4.8 (±3 px)",
        "edge 4 ratio window: l/l1 4..6 (±3 px)",
    ]
    three, four = (bands[k] for k in sorted(bands))
    # the windows overlap along the line (4.0..4.8) but not on the figure
    assert three.get_x() < four.get_x() < three.get_x() + three.get_width()
    low = min(three.get_y(), four.get_y())
    assert low + min(three.get_height(), four.get_height()) <= max(three.get_y(), four.get_y())
    colours = {to_rgba(p.get_facecolor())[:3] for p in bands.values()}
    edges = {to_rgba(c)[:3] for c in ("tab:green", "tab:red", "0.6")}
    assert len(colours) == 2 and not colours & edges
    legend = _legend_texts(ax)
    assert set(bands) <= set(legend) and "level allowance" in legend
    (allowance,) = [h for h in ax.get_legend().legend_handles if h.get_label() == "level allowance"]
    assert allowance.get_hatch() and not allowance.get_fill()


def _box_rows(ax):
    return [p for p in ax.patches if p.get_height() == 1]


def test_an_explanation_figure_colours_every_row_and_says_why_and_shows_the_detection():
    pytest.importorskip("matplotlib")
    import dataclasses

    import vislandmark as vl
    from vislandmark.recognition.explain import explain
    from vislandmark.viz.plots import explanation_figure

    frame = vl.synth.render_mark("outlet", 3.0).image
    box = (227, 217, 284, 262)
    outlet = vl.builtin_target("outlet")
    found = explain(vl.Recognizer([outlet]), frame, outlet, box)
    assert found.stage == "found" and found.detection is not None
    ax = explanation_figure(frame, found).axes[0]
    assert len(_box_rows(ax)) == box[3] - box[1]
    legend = _legend_texts(ax)
    assert {"detection: horizontal find", "detection: extent", "detection: centre"} <= set(legend)
    x0, y0, x1, y1 = found.detection.box
    assert any(
        (p.get_x(), p.get_y(), p.get_width(), p.get_height()) == (x0, y0, x1 - x0, y1 - y0)
        for p in ax.patches
    )
    assert {"carries the identifier", "no edge", "too few edges"} <= set(legend)

    edges = list(outlet.horizontal[0].edges)
    edges[3] = dataclasses.replace(edges[3], level=(-50.0, -30.0))
    broken = dataclasses.replace(
        outlet, horizontal=(dataclasses.replace(outlet.horizontal[0], edges=tuple(edges)),)
    )
    why = explain(vl.Recognizer([outlet]), frame, broken, box)
    assert [row for row, _ in why.outcome] == list(range(box[1], box[3]))
    ax = explanation_figure(frame, why).axes[0]
    assert len(_box_rows(ax)) == box[3] - box[1]
    assert "fails on level" in _legend_texts(ax)
    assert not any(label.startswith("detection") for label in _legend_texts(ax))
