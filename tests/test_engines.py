"""The compiled kernels (engine "numba") give exactly what the NumPy code gives.

The NumPy code is the reference: every scene of the simulator, random frames and random
identifiers are run through both engines and the edges, matches, clusters and detections are
compared field by field, dtypes included; and each stage of recognition alone, both engines on
the same inputs (the NumPy engine's), so that a disagreement names its stage.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark import _engine, synth
from vislandmark.extraction.areas import area_edges, gather_areas
from vislandmark.extraction.edges import _extract
from vislandmark.matching import IdentifierTable, match_identifiers
from vislandmark.matching.match import match_areas
from vislandmark.recognition import ClusterParams
from vislandmark.recognition.clustering import cluster_labels, clusters, refine
from vislandmark.recognition.vertical import best_in_areas, local_areas, vertical_evidence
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
    monkeypatch.delenv("VISLANDMARK_ENGINE", raising=False)
    monkeypatch.setattr(_engine, "numba_problem", lambda: "Numba is not installed")
    assert _engine.resolve_engine("auto") == "numpy"
    assert vl.Recognizer([vl.builtin_target("outlet")]).engine == "numpy"
    with pytest.raises(
        ImportError, match=r"numba is not installed: pip install 'vislandmark\[fast\]'"
    ):
        _engine.resolve_engine("numba")


def test_a_numba_that_does_not_import_falls_back_with_a_warning(monkeypatch):
    monkeypatch.delenv("VISLANDMARK_ENGINE", raising=False)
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
def test_auto_takes_the_kernels_when_numba_is_installed(monkeypatch):
    monkeypatch.delenv("VISLANDMARK_ENGINE", raising=False)
    assert vl.Recognizer([vl.builtin_target("outlet")]).engine == "numba"


def test_importing_the_package_does_not_import_numba():
    import subprocess
    import sys

    code = "import sys, vislandmark; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@needs_numba
def test_the_warm_up_after_installing_compiles_every_kernel_a_frame_calls():
    """What a Recognizer runs when Numba had to compile (the first run after installing):
    afterwards no frame, of any kind, compiles a kernel."""
    from vislandmark.recognition.recognizer import _load_kernels

    _load_kernels()
    dispatchers = {
        f"{stage}.{name}": fn
        for stage in ("extraction", "matching", "recognition")
        for name, fn in vars(_engine.kernels(stage)).items()
        if hasattr(fn, "signatures")
        and not name.startswith("_")
        and fn.py_func.__module__.endswith(f"{stage}._kernels")
    }
    assert set(dispatchers) == {
        "extraction.lookup",
        "extraction.edges_from_mask",
        "extraction.area_edges",
        "extraction.gather_areas",
        "matching.match",
        "matching.match_areas",
        "recognition.clusters",
        "recognition.cluster_labels",
        "recognition.refine",
        "recognition.local_areas",
        "recognition.best_in_areas",
        "recognition.column_ends",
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
            lambda engine, log=log: vl.extract_edges(log, axis=axis, engine=engine, **options)
        )
        assert_same_arrays(numpy_edges, numba_edges, EDGE_FIELDS)


@needs_numba
@pytest.mark.parametrize("axis, which", [("rows", "horizontal"), ("cols", "vertical")])
def test_matches_are_the_same_for_every_identifier_alone_and_together(scene_logs, axis, which):
    identifiers = [i for t in vl.builtin_targets() for i in getattr(t, which)]
    together = IdentifierTable(identifiers)
    found = 0
    for log in scene_logs.values():
        edges = vl.extract_edges(log, axis=axis)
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
def test_real_photographs_merge_and_conflict_alike():
    """Photographs where one target's finds overlap (merged into one detection) and where two
    targets fire on one place (conflicts): the same detections, conflicts included."""
    data = Path(__file__).parent / "data"
    targets = [vl.load_target(data / "chess-run.yaml"), *vl.builtin_targets()]
    conflicts = 0
    for photo in ["grace_hopper.jpg", "left01.jpg", "left04.jpg", "left06.jpg"]:
        frame = cv2.imread(str(data / photo), cv2.IMREAD_GRAYSCALE)
        numpy_result, numba_result = both_engines(
            lambda engine, f=frame: vl.Recognizer(targets, engine=engine).recognize(f)
        )
        assert numpy_result.detections == numba_result.detections, photo
        conflicts += sum(bool(d.conflicts) for d in numpy_result.detections)
    assert conflicts >= 4


@needs_numba
@pytest.mark.parametrize("direct_pixels", [0, 10**9])
def test_both_ways_of_taking_the_local_areas_edges_agree(monkeypatch, direct_pixels):
    from vislandmark.extraction import areas

    monkeypatch.setattr(areas, "DIRECT_AREA_PIXELS", direct_pixels)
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
        lambda engine: vl.extract_edges(
            frame,
            axis=axis,
            threshold=threshold,
            min_contrast=min_contrast,
            step=step,
            engine=engine,
        )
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
    edges = vl.extract_edges(frame, threshold=10, min_contrast=5)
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
    stages = numpy_stages(vl.Recognizer(targets, threshold=10, min_contrast=5), frame)
    for check in STAGE_CHECKS.values():
        check(stages)


def numpy_stages(recognizer: vl.Recognizer, frame: np.ndarray) -> SimpleNamespace:
    """Every stage's input and output on one frame, by the NumPy engine (the recognizer's
    tables and options)."""
    one = SimpleNamespace(recognizer=recognizer, cluster=recognizer.cluster, rows=recognizer._rows)
    one.log = recognizer.table.apply(frame, engine="numpy")
    one.edges_args = (recognizer.threshold, recognizer.min_contrast, recognizer.row_step)
    one.edges = _extract(one.log, "rows", *one.edges_args, None, "numpy")
    one.matches = match_identifiers(one.edges, one.rows, engine="numpy")
    one.candidates = clusters(one.matches, one.rows, one.cluster, engine="numpy")
    one.refined = refine(one.log, one.candidates, engine="numpy")
    wanted = [
        (k, j, alternative)
        for k, ident in enumerate(one.candidates.ident)
        for j, alternative in recognizer._vertical_of_ident[ident]
    ]
    one.wanted = wanted
    one.cols = recognizer._cols
    if not wanted:
        return one
    wanted = sorted(wanted, key=lambda w: w[1])
    one.candidate = np.array([k for k, _, _ in wanted], np.int64)
    one.which = np.array([j for _, j, _ in wanted], np.int64)
    one.areas = local_areas(
        one.refined, one.candidate, one.which, one.cols.margin, one.log.shape, engine="numpy"
    )
    one.cols_args = (recognizer.threshold, recognizer.min_contrast, recognizer.col_step)
    one.area_edges = area_edges(one.log, one.areas.rectangles, *one.cols_args, engine="numpy")
    one.area_matches, one.find_bounds = match_areas(
        one.area_edges, one.areas.which, one.cols, engine="numpy"
    )
    one.area_labels = cluster_labels(one.area_matches, one.cols.step, one.cluster, engine="numpy")
    one.best = best_in_areas(
        one.area_matches, one.area_labels, one.areas, one.find_bounds, engine="numpy"
    )
    return one


def assert_same(a, b, what: str) -> None:
    assert type(a) is type(b), what
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, what
        np.testing.assert_array_equal(a, b, err_msg=what)
    elif isinstance(a, (tuple, list)) and not hasattr(a, "_fields"):
        assert len(a) == len(b), what
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{what}[{i}]")
    elif hasattr(a, "_fields"):  # a named tuple
        for name in a._fields:
            assert_same(getattr(a, name), getattr(b, name), f"{what}.{name}")
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{what}.{f.name}")
    else:
        assert a == b, what


def check_edges_rows(one) -> None:
    found = _extract(one.log, "rows", *one.edges_args, None, "numba")
    assert_same(found, one.edges, "edges along the rows")


def check_matching(one) -> None:
    found = match_identifiers(one.edges, one.rows, engine="numba")
    assert_same(found, one.matches, "matches of the horizontal identifiers")


def check_clustering(one) -> None:
    found = clusters(one.matches, one.rows, one.cluster, engine="numba")
    assert_same(found, one.candidates, "candidates")
    labels = both_engines(
        lambda engine: cluster_labels(one.matches, one.rows.step, one.cluster, engine=engine)
    )
    assert_same(labels[1], labels[0], "cluster labels of the horizontal finds")


def check_refine(one) -> None:
    found = refine(one.log, one.candidates, engine="numba")
    assert_same(found, one.refined, "sub-pixel boxes")


def check_local_areas(one) -> None:
    if not one.wanted:
        return
    found = local_areas(
        one.refined, one.candidate, one.which, one.cols.margin, one.log.shape, engine="numba"
    )
    assert_same(found, one.areas, "local areas")


def check_area_edges(one) -> None:
    if not one.wanted:
        return
    for direct_pixels in (0, 10**9):
        found = area_edges(
            one.log,
            one.areas.rectangles,
            *one.cols_args,
            engine="numba",
            direct_pixels=direct_pixels,
        )
        assert_same(found, one.area_edges, f"edges of the areas, direct_pixels={direct_pixels}")
    for g, area in enumerate(one.areas.rectangles.tolist()):
        alone = _extract(one.log, "cols", *one.cols_args, tuple(area), "numpy")
        assert_same_arrays(one.area_edges.area(g), alone, EDGE_FIELDS)
    union = _extract(one.log, "cols", *one.cols_args, None, "numpy")
    gathered = gather_areas(union, one.areas.rectangles, engine="numba")
    assert_same(gathered, one.area_edges, "edges gathered from the whole frame's")


def check_match_areas(one) -> None:
    if not one.wanted:
        return
    found = match_areas(one.area_edges, one.areas.which, one.cols, engine="numba")
    assert_same(found, (one.area_matches, one.find_bounds), "matches in the areas")
    for g, j in enumerate(one.areas.which.tolist()):
        alone = match_identifiers(
            one.area_edges.area(g), IdentifierTable([one.cols.identifiers[j]])
        )
        part = one.area_matches.subset(slice(*one.find_bounds[g : g + 2].tolist()))
        for name in ("line", "first", "last", "l1"):
            np.testing.assert_array_equal(getattr(part, name), getattr(alone, name))


def check_vertical_clustering(one) -> None:
    if not one.wanted:
        return
    found = cluster_labels(one.area_matches, one.cols.step, one.cluster, engine="numba")
    assert_same(found, one.area_labels, "cluster labels of the vertical finds")


def check_best_in_areas(one) -> None:
    if not one.wanted:
        return
    args = (one.area_matches, one.area_labels, one.areas, one.find_bounds)
    assert_same(best_in_areas(*args, engine="numba"), one.best, "best vertical find per area")


def check_vertical_evidence(one) -> None:
    def evidence(engine):
        return vertical_evidence(
            one.log,
            one.refined,
            one.wanted,
            one.cols,
            threshold=one.recognizer.threshold,
            min_contrast=one.recognizer.min_contrast,
            step=one.recognizer.col_step,
            cluster=one.cluster,
            engine=engine,
        )

    numpy_found, numba_found = both_engines(evidence)
    assert numba_found == numpy_found


STAGE_CHECKS = {
    "edges_rows": check_edges_rows,
    "matching": check_matching,
    "clustering": check_clustering,
    "refine": check_refine,
    "local_areas": check_local_areas,
    "area_edges": check_area_edges,
    "match_areas": check_match_areas,
    "vertical_clustering": check_vertical_clustering,
    "best_in_areas": check_best_in_areas,
    "vertical_evidence": check_vertical_evidence,
}


@pytest.fixture(scope="module")
def scene_stages() -> list[SimpleNamespace]:
    """The NumPy engine's stages on every scene, with the default clustering and a tight one."""
    recognizers = [
        vl.Recognizer(vl.builtin_targets(), engine="numpy"),
        vl.Recognizer(
            vl.builtin_targets(),
            cluster=ClusterParams(tolerance=0, tolerance_ratio=0, max_gap=0),
            engine="numpy",
        ),
    ]
    return [
        numpy_stages(recognizer, synth.render_lab(name).image)
        for recognizer in recognizers
        for name in synth.scene_names()
    ]


@needs_numba
@pytest.mark.parametrize("stage", sorted(STAGE_CHECKS))
def test_each_stage_gives_the_same_on_the_same_inputs(scene_stages, stage):
    for one in scene_stages:
        STAGE_CHECKS[stage](one)
    assert sum(len(one.wanted) for one in scene_stages) > 20
    assert sum(len(one.area_matches) for one in scene_stages if one.wanted) > 100


@needs_numba
def test_matching_grows_its_room_when_the_finds_outnumber_it():
    stripes = np.where(np.arange(200) % 10 < 5, 50, 200).astype(np.uint8)
    log = np.ascontiguousarray(np.repeat(stripes[:, None], 40, axis=1))
    edges = [
        {"direction": "rising", "contrast": [20, 255]},
        {"side": "right", "distance": [1, 190], "direction": "falling", "contrast": [20, 255]},
        {"side": "right", "ratio": [0, 20], "direction": "rising", "contrast": [20, 255]},
    ]
    identifier = parse_target({"name": "many", "horizontal": {"edges": edges}}).horizontal[0]
    table = IdentifierTable([vl.builtin_target("outlet").vertical[0], identifier])
    areas = np.array([[0, 0, 40, 200], [2, 0, 6, 200]], np.int64)
    found = area_edges(log, areas, 40, 20, 1, engine="numpy")
    numpy_found, numba_found = both_engines(
        lambda engine: match_areas(found, np.array([0, 1]), table, engine=engine)
    )
    assert_same(numba_found, numpy_found, "matches in the areas")
    assert len(numpy_found[0]) > 4 * len(found) + 256 * 2  # more than the kernel's first room
    columns = match_identifiers(vl.extract_edges(log, axis="cols"), [identifier], engine="numpy")
    assert len(columns) > 4 * len(vl.extract_edges(log, axis="cols")) + 256
    assert_same(
        match_identifiers(vl.extract_edges(log, axis="cols"), [identifier], engine="numba"),
        columns,
        "matches along the columns",
    )


@needs_numba
@pytest.mark.parametrize("roll", [-15.0, -6.5, 0.0, 9.0, 15.0])
def test_rolled_marks_give_the_same_slopes_and_centres_on_both_engines(roll):
    """The finds' slopes (the roll) and the anchors placed with them, to the bit."""
    for mark, distance in (("gray-squares", 2.5), ("blackboard", 4.0), ("outlet", 1.5)):
        frame = synth.render_mark(mark, distance, roll=roll, illumination=0.7, seed=3).image
        one = numpy_stages(vl.Recognizer(vl.builtin_targets(), engine="numpy"), frame)
        check_refine(one)
        if roll != 0.0:
            assert np.count_nonzero(one.refined[:, 6]) > 0, mark
        numpy_result, numba_result = both_engines(
            lambda engine, frame=frame: vl.Recognizer(
                vl.builtin_targets(), engine=engine
            ).recognize(frame)
        )
        assert numpy_result.detections and numpy_result.detections == numba_result.detections
