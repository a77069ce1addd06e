"""``track --ranges`` on a recorded drive: each detection measures its mark's range from its
target's size, the JSON line says it, and without the option nothing changes."""

import json
import math

import pytest

pytest.importorskip("rosbags")

from vislandmark.apps.recording import record_drive  # noqa: E402
from vislandmark.cli import EXIT_OK, main  # noqa: E402
from vislandmark.synth.drive import simulate_drive  # noqa: E402


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    drive = simulate_drive(2.0, 10.0, seed=2)
    folder = tmp_path_factory.mktemp("ranges")
    record_drive(drive, folder / "drive", "mcap")
    drive.mark_map().save(folder / "map.yaml")
    drive.camera.save(folder / "camera.yaml")
    return drive, folder


def _lines(folder, capsys, *extra):
    args = ["track", str(folder / "drive"), "--map", str(folder / "map.yaml"), "--json"]
    assert main([*args, *extra]) == EXIT_OK
    out = capsys.readouterr().out
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def test_track_ranges_measures_each_used_marks_range_within_its_size_error(recorded, capsys):
    drive, folder = recorded
    marks = {m.id: m for m in drive.mark_map().marks}
    plain = _lines(folder, capsys)
    ranged = _lines(folder, capsys, "--ranges")
    assert not any("range_m" in d for line in plain for d in line["marks"] + line["unused"])
    checked = 0
    for line in ranged:
        x, y, _ = drive.truth[line["frame"]]
        for used in line["marks"]:
            mark = marks[used["id"]]
            assert "range_m" in used
            true = math.hypot(mark.x - x, mark.y - y)
            assert abs(used["range_m"] / true - 1) < 0.1, (line["frame"], used)
            checked += 1
    assert checked >= 10
    claimed = [line for line in ranged if line["pose"] is not None]
    assert len(claimed) >= 0.8 * len(ranged)
