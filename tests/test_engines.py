"""The compiled kernels (engine "numba") give exactly what the NumPy code gives.

The NumPy code is the reference: every scene of the simulator, random frames and random
identifiers are run through both engines and the edges, matches, clusters and detections are
compared field by field, dtypes included.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark import _engine, synth
from vislandmark.matching import IdentifierTable, match_identifiers
from vislandmark.recognition import ClusterParams
from vislandmark.targets import parse_target

needs_numba = pytest.mark.skipif(not _engine.available(), reason="needs the fast extra (Numba)")

EDGE_FIELDS = ("line", "pos", "direction", "high", "low")
MATCH_FIELDS = ("line", "index", "first", "last", "l1", "ident")


def assert_same_arrays(a, b, fields) -> None:
    assert len(a) == len(b)
    for name in fields:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        assert x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)


def both_engines(fn):
    return fn("numpy"), fn("numba")


@pytest.fixture(scope="module")
def scene_logs() -> dict[str, np.ndarray]:
    table = vl.LogTable.thesis()
    return {name: table.apply(synth.render_lab(name).image) for name in synth.scene_names()}


def test_an_unknown_engine_is_refused_by_name():
    log = np.zeros((20, 20), np.uint8)
    with pytest.raises(ValueError, match="`engine` must be one of 'auto', 'numpy', 'numba'"):
        vl.extract_edges(log, engine="gpu")
    with pytest.raises(ValueError, match="`engine`"):
        vl.Recognizer([vl.builtin_target("outlet")], engine="fast")
    with pytest.raises(ValueError, match="`engine`"):
        vl.LogTable.thesis().apply(log, engine="gpu")
    with pytest.raises(ValueError, match="`engine`"):
        match_identifiers(
            vl.extract_edges(log), [vl.builtin_target("outlet").horizontal[0]], engine=None
        )


def test_without_numba_auto_is_numpy_and_numba_says_how_to_install(monkeypatch):
    monkeypatch.setattr(_engine, "numba_problem", lambda: "Numba is not installed")
    assert _engine.resolve_engine("auto") == "numpy"
    assert vl.Recognizer([vl.builtin_target("outlet")]).engine == "numpy"
    with pytest.raises(
        ImportError, match=r"numba is not installed: pip install 'vislandmark\[fast\]'"
    ):
        _engine.resolve_engine("numba")


def test_a_numba_that_does_not_import_falls_back_with_a_warning(monkeypatch):
    problem = "Numba is installed but does not import (ImportError: built for another NumPy)"
    monkeypatch.setattr(_engine, "numba_problem", lambda: problem)
    with pytest.warns(RuntimeWarning, match="built for another NumPy.*the NumPy code runs"):
        assert _engine.resolve_engine("auto") == "numpy"
    with pytest.raises(ImportError, match="does not import"):
        vl.Recognizer([vl.builtin_target("outlet")], engine="numba")


def test_the_environment_variable_sets_what_auto_means(monkeypatch):
    monkeypatch.setenv("VISLANDMARK_ENGINE", "numpy")
    assert vl.Recognizer([vl.builtin_target("outlet")]).engine == "numpy"
    assert vl.Recognizer([vl.builtin_target("outlet")], engine="numpy").engine == "numpy"
    monkeypatch.setenv("VISLANDMARK_ENGINE", "gpu")
    with pytest.raises(ValueError, match="VISLANDMARK_ENGINE='gpu' must be auto, numpy or numba"):
        vl.Recognizer([vl.builtin_target("outlet")])
    monkeypatch.setattr(_engine, "numba_problem", lambda: "Numba is not installed")
    monkeypatch.setenv("VISLANDMARK_ENGINE", "numba")
    with pytest.raises(ImportError, match="needs Numba"):
        vl.Recognizer([vl.builtin_target("outlet")])


def test_a_bad_engine_variable_is_one_line_on_the_command_line(monkeypatch, capsys, tmp_path):
    from vislandmark.cli import main

    monkeypatch.setenv("VISLANDMARK_ENGINE", "fastest")
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert "VISLANDMARK_ENGINE='fastest'" in err and "Traceback" not in err
    assert not (tmp_path / "demo").exists()


def test_an_identifier_of_one_edge_is_refused_by_the_table():
    from vislandmark.targets import EdgeSpec, Identifier

    one = Identifier(edges=(EdgeSpec(direction=1, contrast=(0.0, 255.0)),), min_lines=1)
    two = vl.builtin_target("outlet").horizontal[0]
    with pytest.raises(ValueError, match="at least two edges.*identifier 1 has 1"):
        IdentifierTable([two, one])


def test_the_packed_tables_hold_the_fields_in_their_named_order():
    from vislandmark import matching

    table = IdentifierTable([i for t in vl.builtin_targets() for i in t.horizontal])
    for k, name in enumerate(matching.ALLOWANCE_FIELDS):
        np.testing.assert_array_equal(table.packed_allowances[k], getattr(table, name))
    for k, name in enumerate(matching.COUNT_FIELDS):
        np.testing.assert_array_equal(table.packed_counts[k], getattr(table, name))


@needs_numba
def test_ten_bit_readings_look_up_alike_and_past_the_table_are_refused():
    values = np.repeat(vl.LogTable.thesis().values, 4)
    table = vl.LogTable(values)
    frame = np.random.default_rng(5).integers(0, 1024, (37, 53)).astype(np.uint16)
    numpy_log, numba_log = both_engines(lambda engine: table.apply(frame, engine=engine))
    np.testing.assert_array_equal(numpy_log, values[frame])
    np.testing.assert_array_equal(numba_log, numpy_log)
    assert numba_log.dtype == np.uint8 and numba_log.shape == frame.shape
    frame[3, 4] = 1024
    for engine in ("numpy", "numba"):
        with pytest.raises(ValueError, match="reading 1024, above 1023"):
            table.apply(frame, engine=engine)
    strided = np.random.default_rng(6).integers(0, 1024, (40, 60)).astype(np.uint16)[::2, ::3]
    np.testing.assert_array_equal(table.apply(strided, engine="numba"), values[strided])
    swapped = strided.astype(">u2")
    for engine in ("numpy", "numba"):
        np.testing.assert_array_equal(table.apply(swapped, engine=engine), values[strided])


@needs_numba
def test_a_huge_step_scans_the_first_line_alike():
    log = np.zeros((20, 40), np.uint8)
    log[:, 20:] = 200
    numpy_edges, numba_edges = both_engines(
        lambda engine: vl.extract_edges(log, step=2**31, engine=engine)
    )
    assert_same_arrays(numpy_edges, numba_edges, EDGE_FIELDS)
    assert numpy_edges.line.tolist() == [0]


@needs_numba
def test_auto_takes_the_kernels_when_numba_is_installed():
    assert vl.Recognizer([vl.builtin_target("outlet")]).engine == "numba"


@needs_numba
def test_a_recognizer_loads_every_kernel_before_its_first_frame():
    from vislandmark import _kernels

    vl.Recognizer([vl.builtin_target("outlet")])
    dispatchers = {
        name: fn
        for name, fn in vars(_kernels).items()
        if hasattr(fn, "signatures") and not name.startswith("_")
    }
    loaded = {name: len(fn.signatures) for name, fn in dispatchers.items()}
    assert all(loaded.values()), loaded
    recognizer = vl.Recognizer(vl.builtin_targets())
    frame = synth.render_lab("lab").image
    recognizer.recognize(frame)
    recognizer.recognize(frame, regions=[(3, 5, 300, 200), (100, 100, 512, 480)])
    vl.Recognizer([vl.builtin_target("outlet")], threshold=25, min_contrast=7).recognize(frame)
    ten_bit = vl.LogTable(np.repeat(vl.LogTable.thesis().values, 4))
    vl.Recognizer(vl.builtin_targets(), table=ten_bit).recognize(frame.astype(np.uint16) * 4)
    assert {name: len(fn.signatures) for name, fn in dispatchers.items()} == loaded


@needs_numba
@pytest.mark.parametrize("axis", ["rows", "cols"])
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"step": 3},
        {"roi": (40, 30, 300, 250)},
        {"roi": (0, 0, 9, 480), "step": 2},
        {"threshold": 12, "min_contrast": 20.3},
        {"threshold": 0, "min_contrast": 0},
    ],
)
def test_edges_are_the_same_on_every_scene(scene_logs, axis, options):
    for log in scene_logs.values():
        numpy_edges, numba_edges = both_engines(
            lambda engine, log=log: vl.extract_edges(log, axis, engine=engine, **options)
        )
        assert_same_arrays(numpy_edges, numba_edges, EDGE_FIELDS)


@needs_numba
@pytest.mark.parametrize("axis, which", [("rows", "horizontal"), ("cols", "vertical")])
def test_matches_are_the_same_for_every_identifier_alone_and_together(scene_logs, axis, which):
    identifiers = [i for t in vl.builtin_targets() for i in getattr(t, which)]
    together = IdentifierTable(identifiers)
    found = 0
    for log in scene_logs.values():
        edges = vl.extract_edges(log, axis)
        for table in [together, *(IdentifierTable([i]) for i in identifiers)]:
            numpy_matches, numba_matches = both_engines(
                lambda engine, t=table, e=edges: match_identifiers(e, t, engine=engine)
            )
            assert_same_arrays(numpy_matches, numba_matches, MATCH_FIELDS)
            found += len(numpy_matches)
    assert found > 1000


@needs_numba
@pytest.mark.parametrize(
    "cluster", [ClusterParams(), ClusterParams(tolerance=0, tolerance_ratio=0, max_gap=0)]
)
def test_detections_are_the_same_on_every_scene(cluster):
    recognizers = {
        engine: vl.Recognizer(vl.builtin_targets(), cluster=cluster, engine=engine)
        for engine in ("numpy", "numba")
    }
    found = 0
    for name in synth.scene_names():
        frame = synth.render_lab(name).image
        results = {e: r.recognize(frame) for e, r in recognizers.items()}
        assert results["numpy"].detections == results["numba"].detections, name
        found += len(results["numpy"].detections)
    assert found >= 10


@needs_numba
@pytest.mark.parametrize("direct_pixels", [0, 10**9])
def test_both_ways_of_taking_the_local_areas_edges_agree(monkeypatch, direct_pixels):
    from vislandmark.recognition import recognizer

    monkeypatch.setattr(recognizer, "DIRECT_AREA_PIXELS", direct_pixels)
    numpy_recognizer = vl.Recognizer(vl.builtin_targets(), engine="numpy")
    numba_recognizer = vl.Recognizer(vl.builtin_targets(), engine="numba")
    for name in ("lab", "fig6.3", "outlet-5.3m", "switch-3.9m-light-left"):
        frame = synth.render_lab(name).image
        expected = numpy_recognizer.recognize(frame).detections
        assert numba_recognizer.recognize(frame).detections == expected, name
        assert expected


@needs_numba
def test_detections_are_the_same_in_regions_and_at_other_steps():
    frame = synth.render_lab("lab").image
    regions = [(0, 0, 256, 480), (200, 300, 512, 480), (10, 10, 20, 20)]
    outlet = vl.builtin_target("outlet")
    sparse = dataclasses.replace(
        outlet,
        name="outlet-every-third-line",
        horizontal=(dataclasses.replace(outlet.horizontal[0], step=3, min_lines=2),),
        vertical=(dataclasses.replace(outlet.vertical[0], step=2, min_lines=2),),
    )
    targets = [sparse, *vl.builtin_targets()]
    numpy_result, numba_result = both_engines(
        lambda engine: vl.Recognizer(targets, engine=engine).recognize(frame, regions=regions)
    )
    assert numpy_result.detections == numba_result.detections
    assert numpy_result.detections


@st.composite
def frames(draw):
    """Blocks of random gray on a random background, with noise: many edges of every kind."""
    height, width = draw(st.integers(1, 60)), draw(st.integers(1, 90))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    frame = np.full((height, width), rng.integers(0, 256), np.int32)
    for _ in range(draw(st.integers(0, 12))):
        y0, x0 = rng.integers(0, height), rng.integers(0, width)
        y1, x1 = y0 + rng.integers(1, 30), x0 + rng.integers(1, 30)
        frame[y0:y1, x0:x1] = rng.integers(0, 256)
    frame += rng.integers(-draw(st.integers(0, 30)), draw(st.integers(0, 30)) + 1, frame.shape)
    return np.clip(frame, 0, 255).astype(np.uint8)


RANGES = st.tuples(st.integers(0, 200), st.integers(0, 255)).map(sorted)


@st.composite
def identifiers(draw):
    """A valid random identifier of 2 to 5 edges, every option drawn."""
    n_edges = draw(st.integers(2, 5))
    edges = []
    for k in range(n_edges):
        edge = {
            "direction": draw(st.sampled_from(["rising", "falling"])),
            "contrast": draw(RANGES),
        }
        if k > 0:
            edge["side"] = draw(st.sampled_from(["left", "right"]))
            if draw(st.booleans()):
                edge["level"] = sorted(draw(st.tuples(st.integers(-80, 80), st.integers(-80, 80))))
        if k == 1:
            near = draw(st.integers(1, 30))
            edge["distance"] = [near, near + draw(st.integers(0, 60))]
        if k > 1:
            low = draw(st.floats(0, 3))
            edge["ratio"] = [round(low, 2), round(low + draw(st.floats(0, 3)), 2)]
            edge["slack"] = draw(st.sampled_from([0, 0.5, 1, 2, 3.7]))
        edges.append(edge)
    return {
        "edges": edges,
        "exclusive": draw(st.booleans()),
        "step": draw(st.sampled_from([1, 1, 2, 3])),
        "min_lines": draw(st.integers(1, 4)),
    }


@needs_numba
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    frame=frames(),
    axis=st.sampled_from(["rows", "cols"]),
    threshold=st.integers(0, 80),
    min_contrast=st.floats(0, 60),
    step=st.integers(1, 4),
)
def test_random_frames_give_the_same_edges(frame, axis, threshold, min_contrast, step):
    numpy_edges, numba_edges = both_engines(
        lambda engine: vl.extract_edges(frame, axis, threshold, min_contrast, step, engine=engine)
    )
    assert_same_arrays(numpy_edges, numba_edges, EDGE_FIELDS)


@needs_numba
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frame=frames(), specs=st.lists(identifiers(), min_size=1, max_size=4))
def test_random_identifiers_give_the_same_matches_and_detections(frame, specs):
    targets = [
        parse_target({"name": f"t{i}", "horizontal": spec, "vertical": {**spec, "margin": 0.5}})
        for i, spec in enumerate(specs)
    ]
    edges = vl.extract_edges(frame, "rows", 10, 5)
    table = IdentifierTable([t.horizontal[0] for t in targets])
    numpy_matches, numba_matches = both_engines(
        lambda engine: match_identifiers(edges, table, engine=engine)
    )
    assert_same_arrays(numpy_matches, numba_matches, MATCH_FIELDS)
    numpy_result, numba_result = both_engines(
        lambda engine: vl.Recognizer(
            targets, threshold=10, min_contrast=5, engine=engine
        ).recognize(frame)
    )
    assert numpy_result.detections == numba_result.detections
