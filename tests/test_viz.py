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
