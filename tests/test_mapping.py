"""The survey's back-end: sightings, odometry, triangulation and the joint estimate of the map.

The drives are the simulator's (rendered, recognised); the association is the truth's
(:func:`vislandmark.synth.sightings.truth_sightings`). The marks placed are checked against
the scene's true marks: within 15 cm of a real one (no phantom), within 5 cm (median 2 cm)
when seen from 10° of parallax or more, and the stated std honest (>= 90 % within 2 sigma on
each axis).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark.mapping import Sighting, estimate_map, parallax, save_survey_plot, triangulate
from vislandmark.mapping.sightings import tracks_of
from vislandmark.pose import Mark, MarkMap, Pose
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.synth.drive import simulate_drive
from vislandmark.synth.sightings import truth_sightings
from vislandmark.tracking.motion import (
    SURVEY_NOISE,
    OdometryTrack,
    frame_increments,
    increment_covariance,
    integrate,
    propagate,
    relative_motion,
)

AISLE_KNOWN = ("Q3", "Q4", "Q7")
TIGHT_SIGMA = math.radians(0.05)
"""About twice the simulator's spread (bearings 0.005-0.012°, elevations 0.004-0.025°): the
honesty test's noise."""


def _recognised(drive):
    wanted = {m.target for m in drive.mark_map()}
    recognizer = vl.Recognizer([t for t in vl.builtin_targets() if t.name in wanted])
    detections = [recognizer.recognize(drive.image(i)).detections for i in range(len(drive))]
    return truth_sightings(drive, detections)


@pytest.fixture(scope="module")
def aisle():
    """A wall of 14 identical marks at coded heights, 6.5 m east and 3 m back in reverse."""
    drive = aisle_drive(aisle_scene(14, 0.7, heights="coded"), AislePath(reverse_s=6.0), fps=6)
    return drive, _recognised(drive)


@pytest.fixture(scope="module")
def lab():
    """The lab drive's first 10 s (forward and back) at 4 frames/s: odometry 3 % long, drifting
    3°/m."""
    drive = simulate_drive(10.0, 4.0)
    return drive, _recognised(drive)


def _known(drive, ids):
    return MarkMap(tuple(m for m in drive.mark_map() if m.id in ids), name="known")


def _true_start(drive):
    return Pose(*drive.truth[0], np.diag([1e-6, 1e-6, 1e-8]))


def _errors(result, drive):
    """Per placed mark: its error (metres), whether each axis is within 2 file std, parallax."""
    truth = drive.mark_map()
    rows = []
    for m in result.placed:
        t = truth.get(m.id)
        ex, ey = m.x - t.x, m.y - t.y
        sx, sy = m.file_std
        rows.append((math.hypot(ex, ey), abs(ex) <= 2 * sx and abs(ey) <= 2 * sy, m.parallax))
    return np.array(rows, dtype=float).reshape(-1, 3)


def _nearest_real(result, drive):
    real = np.array([[m.x, m.y] for m in drive.scene.mark_map().marks])
    placed = np.array([[m.x, m.y] for m in result.map.marks])
    return np.min(np.hypot(*(placed[:, None, :] - real[None]).transpose(2, 0, 1)), axis=1)


# the input


def test_a_sighting_refuses_bad_values_naming_the_parameter():
    with pytest.raises(ValueError, match="`frame`"):
        Sighting(-1, "A", "t", 0.0)
    with pytest.raises(TypeError, match="`mark`"):
        Sighting(0, "", "t", 0.0)
    with pytest.raises(TypeError, match="`target`"):
        Sighting(0, "A", None, 0.0)
    with pytest.raises(ValueError, match="`bearing`"):
        Sighting(0, "A", "t", math.inf)
    with pytest.raises(ValueError, match="`elevation`"):
        Sighting(0, "A", "t", 0.0, 2.0)


def test_tracks_refuse_sightings_that_disagree_with_the_map_or_each_other():
    known = MarkMap([Mark("K", "plate", 0.0, 0.0)])
    with pytest.raises(ValueError, match=r"sightings\[1\]` gives mark 'K' the target 'outlet'"):
        tracks_of([Sighting(0, "K", "plate", 0.1), Sighting(1, "K", "outlet", 0.1)], 5, known)
    with pytest.raises(ValueError, match=r"sightings\[1\]` gives mark 'n1' the target 'b'"):
        tracks_of([Sighting(0, "n1", "a", 0.1), Sighting(1, "n1", "b", 0.1)], 5, known)
    with pytest.raises(ValueError, match=r"`sightings\[0\]` and `sightings\[2\]` both put"):
        tracks_of(
            [Sighting(3, "n1", "a", 0.1), Sighting(1, "n1", "a", 0), Sighting(3, "n1", "a", 0)],
            5,
            None,
        )
    with pytest.raises(ValueError, match="frame 7, but the drive has 5 frames"):
        tracks_of([Sighting(7, "n1", "a", 0.1)], 5, None)
    with pytest.raises(TypeError, match=r"sightings\[0\]"):
        tracks_of([(0, "n1", "a", 0.1)], 5, None)
    tracks = tracks_of(
        [Sighting(4, "n1", "a", 0.3), Sighting(2, "K", "plate", 0.1), Sighting(1, "n1", "a", 0.2)],
        5,
        known,
    )
    assert [t.mark for t in tracks] == ["K", "n1"] and tracks[0].known
    assert tracks[1].frames.tolist() == [1, 4] and tracks[1].index.tolist() == [2, 0]
    assert np.isnan(tracks[1].elevations).all()


def test_frame_increments_from_odometry_samples_or_given_and_refusals(lab):
    drive, _ = lab
    stamps, d, dturn = frame_increments(drive.stamps, drive.odometry)
    track = OdometryTrack(drive.odometry)
    expected = np.array([track.between(a, b) for a, b in zip(stamps[:-1], stamps[1:])])
    assert np.allclose(np.column_stack([d, dturn]), expected)
    again = frame_increments(drive.stamps, np.column_stack([d, dturn]))
    assert np.array_equal(again[1], d) and np.array_equal(again[2], dturn)
    with pytest.raises(ValueError, match="odometry` covers"):
        frame_increments(drive.stamps + 30.0, drive.odometry)
    with pytest.raises(ValueError, match=r"shape \(39, 2\)"):
        frame_increments(drive.stamps, np.zeros((98, 2)))
    with pytest.raises(ValueError, match="strictly increasing"):
        frame_increments(drive.stamps[::-1], np.zeros((39, 2)))


def test_propagation_with_no_calibration_is_the_motion_model_and_runs_back_to_its_start():
    rng = np.random.default_rng(3)
    d, dturn = rng.normal(0.05, 0.05, 50), rng.normal(0.0, 0.05, 50)
    start = np.array([1.0, -2.0, 0.4])
    forward = propagate(start, d, dturn, 0.0, 0.0)
    assert np.allclose(forward, integrate(start, d, dturn)[1:])
    corrected = propagate(start, d, dturn, 0.03, -0.02)
    assert np.allclose(corrected, integrate(start, 0.98 * d, dturn - 0.03 * np.abs(d))[1:])
    back = propagate(corrected[-1], d, dturn, 0.03, -0.02, backwards=True)
    assert np.allclose(back[0], start) and np.allclose(back[1:], corrected[:-1])


def test_the_calibration_derivatives_match_finite_differences():
    d, dturn = np.array([0.1, -0.05, 0.2]), np.array([0.02, -0.1, 0.0])
    _, jac = relative_motion(d, dturn, 0.04, 0.01)
    for k, step in enumerate(np.eye(2) * 1e-7):
        hi, _ = relative_motion(d, dturn, 0.04 + step[0], 0.01 + step[1])
        lo, _ = relative_motion(d, dturn, 0.04 - step[0], 0.01 - step[1])
        assert np.allclose((hi - lo) / 2e-7, jac[:, :, k], atol=1e-7)


def test_increment_covariances_are_positive_definite_and_grow_with_the_distance():
    cov = increment_covariance(
        np.array([0.0, 0.01, 0.1, -0.1]), np.array([0.0, 0.0, 0.05, 0.05]), SURVEY_NOISE
    )
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    assert np.trace(cov[2]) > np.trace(cov[1]) > np.trace(cov[0])
    # In reverse the sideways error of a turn lies on the other side; the variances are equal.
    assert np.allclose(np.diagonal(cov[2]), np.diagonal(cov[3]))
    assert cov[2][1, 2] == pytest.approx(-cov[3][1, 2])


def test_the_numpy_factors_derivatives_match_finite_differences_in_gtsams_tangent_spaces():
    gtsam = pytest.importorskip("gtsam")
    from vislandmark.mapping.factors import (
        CALIBRATION_KEY,
        ElevationFactors,
        OdometryFactors,
        State,
        height_key,
        mark_key,
        pose_key,
        robust_whiten,
    )

    rng = np.random.default_rng(5)
    values = gtsam.Values()
    poses = integrate([0.3, -0.2, 0.7], rng.normal(0.2, 0.1, 4), rng.normal(0.0, 0.2, 4))
    for i, p in enumerate(poses):
        values.insert(pose_key(i), gtsam.Pose2(*p))
    values.insert(CALIBRATION_KEY, np.array([0.04, -0.02]))
    for j, xy in enumerate([(2.0, 3.0), (-1.0, 2.5)]):
        values.insert(mark_key(j), gtsam.Point2(*xy))
        values.insert(height_key(j), np.array([1.3 + 0.2 * j]))
    d, dturn = rng.normal(0.2, 0.05, 4), rng.normal(0.0, 0.1, 4)
    odometry = OdometryFactors(0, d, dturn, increment_covariance(d, dturn, SURVEY_NOISE), True)
    frames, marks = np.array([0, 1, 2, 3, 4, 2]), np.array([0, 0, 1, 1, 0, 0])
    measured = rng.normal(0.1, 0.05, 6)
    elevation = ElevationFactors(frames, marks, measured, 1.0, 0.01, {1: 1.5}, 1.345)

    def residuals(vals):
        state = State(vals, 0, [0, 1], [0], True)
        return np.concatenate(
            [
                odometry._linear(state, False)[0].ravel(),
                robust_whiten(elevation.residuals(state), 1.345)[0],
            ]
        )

    state = State(values, 0, [0, 1], [0], True)
    factors = odometry.linearize(state) + elevation.linearize(state)
    assert np.abs(elevation.residuals(state)).max() > 1.345
    rows = np.cumsum([0] + [f.rows() for f in factors])
    dims = {"x": 3, "l": 2, "h": 1, "c": 2}
    for n, f in enumerate(factors):
        a, b = f.jacobian()
        col = 0
        for key in f.keys():
            dim = dims[chr(gtsam.Symbol(key).chr())]
            for k in range(dim):
                step = np.zeros(dim)
                step[k] = 1e-6
                delta = gtsam.VectorValues()
                delta.insert(key, step)
                hi = residuals(values.retract(delta))[rows[n] : rows[n + 1]]
                delta = gtsam.VectorValues()
                delta.insert(key, -step)
                lo = residuals(values.retract(delta))[rows[n] : rows[n + 1]]
                assert np.allclose((hi - lo) / 2e-6, a[:, col + k], rtol=1e-4, atol=1e-5)
            col += dim
        assert np.allclose(b, -residuals(values)[rows[n] : rows[n + 1]])


# triangulation


def _rays(mark, origins):
    rel = np.asarray(mark) - np.asarray(origins)
    return np.arctan2(rel[:, 1], rel[:, 0])


def test_rays_to_a_point_meet_there_and_their_parallax_is_their_spread():
    origins = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.2]])
    tri = triangulate(origins, _rays([1.0, 3.0], origins))
    assert not tri.reason and np.allclose(tri.xy, [1.0, 3.0], atol=1e-9)
    spread = math.atan2(3.0, 1.0) - math.atan2(2.8, -1.0)
    assert tri.parallax == pytest.approx(abs(spread)) and tri.rms < 1e-9
    assert parallax(np.radians([350.0, 10.0, 5.0])) == pytest.approx(math.radians(20.0))
    assert parallax([1.0]) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-math.pi, math.pi),
    st.booleans(),
    st.integers(0, 2**31 - 1),
)
def test_triangulation_turns_and_mirrors_with_the_world(tx, ty, turn, mirror, seed):
    rng = np.random.default_rng(seed)
    origins = np.column_stack([np.linspace(-1.0, 1.0, 6), rng.uniform(-0.2, 0.2, 6)])
    mark = np.array([rng.uniform(-1, 1), rng.uniform(2, 4)])
    directions = _rays(mark, origins) + rng.normal(0, 1e-3, 6)
    base = triangulate(origins, directions)
    assert not base.reason
    c, s = math.cos(turn), math.sin(turn)
    flip = np.diag([1.0, -1.0]) if mirror else np.eye(2)
    rot = np.array([[c, -s], [s, c]]) @ flip
    moved = triangulate(origins @ rot.T + [tx, ty], (-directions if mirror else directions) + turn)
    assert np.allclose(moved.xy, rot @ base.xy + [tx, ty], atol=1e-7)
    assert moved.parallax == pytest.approx(base.parallax, abs=1e-9)


def test_rays_that_do_not_meet_are_refused_not_placed():
    origins = np.array([[x, 0.0] for x in np.linspace(0.0, 2.0, 8)])
    two_marks = np.where(np.arange(8) < 4, _rays([0.5, 3.0], origins), _rays([1.6, 3.0], origins))
    tri = triangulate(origins, two_marks)
    assert tri.xy is None and "do not meet" in tri.reason and "miss" in tri.reason
    away = triangulate(origins, _rays([1.0, -3.0], origins) + math.pi)
    assert away.xy is None and "point away" in away.reason
    far = triangulate(origins, _rays([1.0, 30.0], origins), min_parallax=0.0)
    assert far.xy is None and ("beyond 10 m" in far.reason or "parallax" in far.reason)
    parallel = triangulate(origins, np.full(8, 1.0))
    assert parallel.xy is None and parallel.reason.startswith("parallax 0.0° under 5.0°")
    two = triangulate(origins[[0, 7]], _rays([1.0, 3.0], origins[[0, 7]]))
    assert two.xy is None and two.reason == "seen in fewer than 3 frames"
    assert not triangulate(origins[[0, 4, 7]], _rays([1.0, 3.0], origins[[0, 4, 7]])).reason


# the joint estimate


def test_the_aisle_survey_places_every_mark_seen_well_near_its_truth(aisle, tmp_path):
    pytest.importorskip("gtsam")
    drive, sightings = aisle
    known = _known(drive, AISLE_KNOWN)
    result = estimate_map(drive.stamps, drive.odometry, sightings, known, camera=drive.camera)
    errors = _errors(result, drive)
    assert len(errors) >= 6
    assert np.all(_nearest_real(result, drive) <= 0.15)
    wide = errors[errors[:, 2] >= math.radians(10.0)]
    assert len(wide) >= 5 and np.all(wide[:, 0] <= 0.05) and np.median(wide[:, 0]) <= 0.02
    assert errors[:, 1].mean() >= 0.9
    truth = drive.mark_map()
    for m in result.placed:
        assert m.height == pytest.approx(truth.get(m.id).height, abs=0.02)
        assert m.mark().seen == len(m.frames) and m.frames == tuple(sorted(m.frames))
    assert result.map.marks[: len(known)] == known.marks
    assert {m.mark for m in result.left_out} | {m.id for m in result.map} >= {
        s.mark for s in sightings
    }
    drift = result.calibration["heading_drift"]
    assert abs(drift - math.radians(3.0)) <= 2 * result.calibration["heading_drift_std"]
    path = tmp_path / "surveyed.yaml"
    result.map.save(path)
    assert MarkMap.load(path) == result.map


def test_the_stated_std_holds_with_a_bearing_noise_near_the_true_one(aisle, lab):
    pytest.importorskip("gtsam")
    drive, sightings = aisle
    result = estimate_map(
        drive.stamps,
        drive.odometry,
        sightings,
        _known(drive, AISLE_KNOWN),
        camera=drive.camera,
        sigma=TIGHT_SIGMA,
    )
    errors = _errors(result, drive)
    assert errors[:, 1].mean() >= 0.9 and np.all(errors[:, 0] <= 0.05)
    drive, sightings = lab
    result = estimate_map(
        drive.stamps,
        drive.odometry,
        sightings,
        prior=_true_start(drive),
        camera=drive.camera,
        sigma=TIGHT_SIGMA,
    )
    assert _errors(result, drive)[:, 1].mean() >= 0.9


def test_the_lab_survey_from_its_start_alone_is_honest_about_the_odometrys_scale(lab):
    pytest.importorskip("gtsam")
    drive, sightings = lab
    start = _true_start(drive)
    result = estimate_map(drive.stamps, drive.odometry, sightings, prior=start, camera=drive.camera)
    errors = _errors(result, drive)
    assert len(result.placed) >= 4 and not any(m.known for m in result.marks)
    # Only the odometry knows distances here: its 3 % scale error cannot be seen from the
    # start alone (every mark 3 % farther fits as well), and the std carries the scale's prior.
    assert result.calibration["scale_std"] > 0.04
    assert errors[:, 1].all()
    assert np.all(errors[:, 0] <= 0.2)
    pose_error, _ = drive.pose_errors(result.poses, range(len(drive)))
    assert np.median(pose_error) <= 0.05
    for m in result.left_out:
        assert m.reason and m.parallax < result.min_parallax
    text = result.summary()
    assert all(f"left out: {m.mark}" in text for m in result.left_out)
    # With the odometry's distances right, the marks are where they are.
    stamps, d, dturn = frame_increments(drive.stamps, drive.odometry)
    scaled = estimate_map(
        stamps, np.column_stack([d / 1.03, dturn]), sightings, prior=start, camera=drive.camera
    )
    errors = _errors(scaled, drive)
    assert len(errors) == len(result.placed) and errors[:, 1].all()
    assert np.all(errors[:, 0] <= 0.05) and np.all(_nearest_real(scaled, drive) <= 0.15)


def test_a_sighting_track_whose_rays_do_not_meet_is_refused_and_a_wrong_one_reported(aisle):
    pytest.importorskip("gtsam")
    drive, sightings = aisle
    merged, q8 = [], {s.frame: s for s in sightings if s.mark == "Q8"}
    for s in sightings:
        if s.mark in ("Q5", "Q6"):
            if (s.mark == "Q5") == (s.frame < 75):
                merged.append(dataclasses.replace(s, mark="P"))
        elif s.mark == "Q7" and s.frame in (60, 61, 90):
            merged.append(dataclasses.replace(s, bearing=q8[s.frame].bearing))
        else:
            merged.append(s)
    result = estimate_map(
        drive.stamps, drive.odometry, merged, _known(drive, AISLE_KNOWN), camera=drive.camera
    )
    left = {m.mark: m for m in result.left_out}
    assert "P" in left and "do not meet" in left["P"].reason
    assert "P" not in {m.id for m in result.map}
    wrong = [o for o in result.outliers if o.mark == "Q7"]
    assert sorted(o.frame for o in wrong) == [60, 61, 90]
    assert all(abs(o.bearing) > 10 and merged[o.sighting].mark == "Q7" for o in wrong)
    assert np.all(_nearest_real(result, drive) <= 0.15)
    assert "outlier: sightings[" in result.summary()


def test_the_survey_mirrors_with_the_world(aisle):
    pytest.importorskip("gtsam")
    drive, sightings = aisle
    known = _known(drive, AISLE_KNOWN)
    stamps, d, dturn = frame_increments(drive.stamps, drive.odometry)
    base = estimate_map(stamps, np.column_stack([d, dturn]), sightings, known)
    mirrored = estimate_map(
        stamps,
        np.column_stack([d, -dturn]),
        [dataclasses.replace(s, bearing=-s.bearing) for s in sightings],
        MarkMap(tuple(dataclasses.replace(m, y=-m.y) for m in known)),
    )
    a = {m.id: (m.x, m.y) for m in base.placed}
    b = {m.id: (m.x, -m.y) for m in mirrored.placed}
    assert a.keys() == b.keys() and np.allclose(list(a.values()), list(b.values()), atol=1e-4)
    # The drift is estimated with its sign mirrored.
    assert mirrored.calibration["heading_drift"] == pytest.approx(
        -base.calibration["heading_drift"], abs=1e-4
    )


def test_without_a_prior_the_known_marks_must_place_the_drive(aisle):
    pytest.importorskip("gtsam")
    drive, sightings = aisle
    with pytest.raises(ValueError, match="`prior` and `known` give nothing"):
        estimate_map(drive.stamps, drive.odometry, sightings)
    with pytest.raises(vl.DegenerateGeometry, match="not fixed without a prior"):
        estimate_map(drive.stamps, drive.odometry, sightings, _known(drive, ("Q4",)))
    with pytest.raises(TypeError, match="`prior`"):
        estimate_map(drive.stamps, drive.odometry, sightings, prior=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="`prior` must have a positive definite covariance"):
        estimate_map(
            drive.stamps, drive.odometry, sightings, prior=Pose(0.0, 0.0, 0.0, np.zeros((3, 3)))
        )


def test_the_report_is_one_json_object_and_the_figure_is_drawn(aisle, tmp_path):
    pytest.importorskip("gtsam")
    drive, sightings = aisle
    result = estimate_map(
        drive.stamps, drive.odometry, sightings, _known(drive, AISLE_KNOWN), camera=drive.camera
    )
    data = json.loads(json.dumps(result.to_json()))
    assert data["frames"] == len(drive) and len(data["poses"]) == len(drive)
    ids = [m["id"] for m in data["marks"]]
    assert ids[:3] == list(AISLE_KNOWN) and all(m["known"] for m in data["marks"][:3])
    first = data["marks"][3]
    assert {"x", "y", "height", "std", "seen", "parallax_deg", "frames", "outliers"} <= set(first)
    assert first["seen"] == len(first["frames"])
    assert [m["id"] for m in data["left_out"]] == [m.mark for m in result.left_out]
    assert data["odometry"]["heading_drift_deg_per_m"] == pytest.approx(
        math.degrees(result.calibration["heading_drift"])
    )
    pytest.importorskip("matplotlib")
    path = tmp_path / "survey.png"
    save_survey_plot(result, path, truth=drive.mark_map())
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
