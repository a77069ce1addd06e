"""The protection radius: checked against misses counted in draws from the mixture and from each
fault mode, and its symmetries (rotating or translating the inputs, widening a covariance)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vislandmark.tracking.integrity import DEFAULT_RISK, gaussian_radius, protection_radius

DRAWS = 200_000


def misses(rng, means, covs, probs, x0, radius) -> float:
    """Share of DRAWS draws from the mixture farther than ``radius`` from ``x0``."""
    means, covs = np.asarray(means, float), np.asarray(covs, float)
    which = rng.choice(len(means), size=DRAWS, p=np.asarray(probs) / np.sum(probs))
    chol = np.linalg.cholesky(covs)
    z = rng.standard_normal((DRAWS, 2))
    x = means[which] + np.einsum("nij,nj->ni", chol[which], z)
    return float(np.mean(np.linalg.norm(x - x0, axis=1) > radius))


def test_a_round_gaussian_at_the_claim_misses_exactly_the_risk():
    rng = np.random.default_rng(1)
    cov = np.eye(2) * 0.04
    r = protection_radius([[1.0, 2.0]], [cov], [1.0], risk=0.01)
    assert r == pytest.approx(0.2 * math.sqrt(-2 * math.log(0.01)), rel=1e-9)
    rate = misses(rng, [[1.0, 2.0]], [cov], [1.0], np.array([1.0, 2.0]), r)
    assert rate == pytest.approx(0.01, rel=0.1)


def test_an_elongated_gaussian_is_covered_and_not_wildly_over_covered():
    rng = np.random.default_rng(2)
    cov = np.array([[0.09, 0.05], [0.05, 0.04]])
    r = protection_radius([[0.0, 0.0]], [cov], [1.0], risk=0.01)
    rate = misses(rng, [[0.0, 0.0]], [cov], [1.0], np.zeros(2), r)
    assert 0.001 < rate <= 0.01


def test_the_mixture_is_covered_and_a_likely_alternative_lies_inside():
    rng = np.random.default_rng(3)
    means = [[0.0, 0.0], [1.4, 0.3], [-0.5, 2.0]]
    covs = [np.eye(2) * 0.01, np.diag([0.09, 0.02]), np.eye(2) * 0.04]
    probs = [0.97, 0.025, 0.005]
    risk = 0.01
    r = protection_radius(means, covs, probs, risk=risk)
    assert r > math.hypot(1.4, 0.3)
    assert misses(rng, means, covs, probs, np.zeros(2), r) <= risk
    # Without the alternatives the radius is the claim's own, far smaller.
    alone = protection_radius(means[:1], covs[:1], [1.0], risk=risk)
    assert alone < 0.4 < r


def test_an_unlikely_alternative_beyond_the_risk_is_left_out():
    means = [[0.0, 0.0], [30.0, 0.0]]
    covs = [np.eye(2) * 0.01] * 2
    r = protection_radius(means, covs, [1 - 1e-6, 1e-6], risk=1e-3)
    assert r < 1.0


def test_each_fault_mode_is_covered_by_its_sub_solution():
    rng = np.random.default_rng(4)
    x0 = np.array([2.0, 1.0])
    subs = np.array([[2.3, 1.0], [1.9, 0.6]])
    sub_covs = np.array([np.diag([0.02, 0.01]), np.eye(2) * 0.03])
    risk = 0.01
    r = protection_radius(
        [x0], [np.eye(2) * 0.005], [1.0], sub_means=subs, sub_covariances=sub_covs, risk=risk
    )
    for k in range(len(subs)):
        rate = misses(rng, subs[k : k + 1], sub_covs[k : k + 1], [1.0], x0, r)
        assert rate <= risk / 3 * 1.2
    # A fault mode far away sets the radius: the separation plus K sigma.
    far = protection_radius(
        [x0], [np.eye(2) * 0.005], [1.0], sub_means=[[5.0, 1.0]], sub_covariances=[np.eye(2) * 0.01]
    )
    assert far == pytest.approx(3.0 + 0.1 * math.sqrt(-2 * math.log(DEFAULT_RISK / 2)))


def test_the_pose_shapes_are_read_as_their_positions():
    pose_cov = np.diag([0.04, 0.01, 0.3])
    assert protection_radius([[1.0, 1.0, 2.0]], [pose_cov], [1.0]) == pytest.approx(
        protection_radius([[1.0, 1.0]], [pose_cov[:2, :2]], [1.0])
    )
    assert gaussian_radius(0.5, pose_cov[:2, :2], 0.01) == pytest.approx(
        0.5 + 0.2 * math.sqrt(-2 * math.log(0.01))
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(risk=0.0), "risk"),
        (dict(risk=1.0), "risk"),
        (dict(probabilities=[-1.0]), "probabilities"),
        (dict(covariances=[[[1.0, 0.0], [0.0, -1.0]]]), "semi-definite"),
        (dict(means=[[0.0, np.nan]]), "means"),
        (dict(claimed=3), "claimed"),
        (dict(sub_means=[[0.0, 0.0]]), "go together"),
    ],
)
def test_bad_input_is_refused_by_name(kwargs, message):
    args = dict(means=[[0.0, 0.0]], covariances=[np.eye(2)], probabilities=[1.0])
    args.update(kwargs)
    means, covs, probs = args.pop("means"), args.pop("covariances"), args.pop("probabilities")
    with pytest.raises(ValueError, match=message):
        protection_radius(means, covs, probs, **args)


coord = st.floats(-5.0, 5.0)
spread = st.floats(0.001, 0.5)


@st.composite
def scenes(draw):
    """A mixture of 1-3 hypotheses and 0-3 sub-solutions with random covariances."""

    def cov():
        a = np.array([[draw(spread), draw(st.floats(-0.5, 0.5))], [0.0, draw(spread)]])
        return a @ a.T + np.eye(2) * 1e-4

    h = draw(st.integers(1, 3))
    k = draw(st.integers(0, 3))
    means = np.array([[draw(coord), draw(coord)] for _ in range(h)])
    covs = np.array([cov() for _ in range(h)])
    probs = np.array([draw(st.floats(0.01, 1.0)) for _ in range(h)])
    subs = np.array([[draw(coord), draw(coord)] for _ in range(k)]).reshape(k, 2)
    sub_covs = np.array([cov() for _ in range(k)]).reshape(k, 2, 2)
    return means, covs, probs, subs, sub_covs


def radius_of(scene, risk=1e-3):
    means, covs, probs, subs, sub_covs = scene
    return protection_radius(
        means, covs, probs, sub_means=subs, sub_covariances=sub_covs, risk=risk
    )


@settings(max_examples=60, deadline=None)
@given(scenes(), st.floats(-math.pi, math.pi), coord, coord)
def test_rotating_and_translating_the_inputs_leaves_the_radius(scene, angle, dx, dy):
    means, covs, probs, subs, sub_covs = scene
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    shift = np.array([dx, dy])
    moved = (
        means @ rot.T + shift,
        rot @ covs @ rot.T,
        probs,
        subs @ rot.T + shift,
        rot @ sub_covs @ rot.T,
    )
    assert radius_of(moved) == pytest.approx(radius_of(scene), rel=1e-6, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(scenes(), st.integers(0, 5), spread, st.floats(-1.0, 1.0))
def test_a_wider_covariance_never_shrinks_the_radius(scene, which, extra, skew):
    means, covs, probs, subs, sub_covs = scene
    wider = np.array([[extra, 0.0], [skew * extra, extra]])
    wider = wider @ wider.T
    covs2, sub_covs2 = covs.copy(), sub_covs.copy()
    if which < len(covs) or not len(sub_covs):
        covs2[which % len(covs)] += wider
    else:
        sub_covs2[which % len(sub_covs)] += wider
    before = radius_of(scene)
    after = radius_of((means, covs2, probs, subs, sub_covs2))
    assert after >= before - 1e-9


@settings(max_examples=40, deadline=None)
@given(scenes(), st.floats(1e-6, 0.1), st.floats(1e-6, 0.1))
def test_a_smaller_risk_never_shrinks_the_radius(scene, a, b):
    small, large = sorted((a, b))
    assert radius_of(scene, small) >= radius_of(scene, large) - 1e-9
