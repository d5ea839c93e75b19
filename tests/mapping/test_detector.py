"""Tests of the Dirichlet detector model (Qian, Fu, Xiao, eq. "Bayes theorem object class")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy import optimize, stats

from semsearch.mapping.detector import (
    CONFIDENCE_FLOOR,
    DirichletDetectorModel,
    normalise_confidences,
)


def _alphas3() -> np.ndarray:
    return np.array([[6.0, 1.5, 1.0], [1.0, 3.0, 2.0], [0.8, 2.0, 5.0]])


def _bayes_by_scipy(alphas: np.ndarray, prior: np.ndarray, L: np.ndarray) -> np.ndarray:
    """The paper's Bayes rule with the Dirichlet pdf from scipy, in linear space."""
    like = np.array([stats.dirichlet.pdf(L, a) for a in alphas])
    post = like * prior
    return post / post.sum()


def test_symmetric_is_the_authors_form() -> None:
    m = DirichletDetectorModel.symmetric(4)
    assert m.n_classes == 4
    assert np.array_equal(m.alphas, np.ones((4, 4)) + 0.1 * np.eye(4))
    assert not m.alphas.flags.writeable


def test_log_likelihood_matches_scipy_dirichlet() -> None:
    m = DirichletDetectorModel(alphas=_alphas3())
    for L in ([0.7, 0.2, 0.1], [0.05, 0.05, 0.9], [1 / 3, 1 / 3, 1 / 3]):
        want = [stats.dirichlet.logpdf(np.array(L), a) for a in _alphas3()]
        np.testing.assert_allclose(m.log_likelihood(L), want, rtol=1e-12)


def test_update_matches_hand_computed_bayes_rule() -> None:
    m = DirichletDetectorModel(alphas=_alphas3())
    prior = np.array([0.2, 0.5, 0.3])
    L = np.array([0.6, 0.3, 0.1])
    np.testing.assert_allclose(m.update(prior, L), _bayes_by_scipy(_alphas3(), prior, L), rtol=1e-12)
    # A textbook number: Dir(2,1) vs Dir(1,2) at L = (0.75, 0.25) has pdfs 1.5 and 0.5.
    two = DirichletDetectorModel.symmetric(2, true_class_alpha=2.0)
    np.testing.assert_allclose(two.update([0.5, 0.5], [0.75, 0.25]), [0.75, 0.25], rtol=1e-12)
    np.testing.assert_allclose(two.update([0.2, 0.8], [0.75, 0.25]), [0.3 / 0.7, 0.4 / 0.7])


def test_update_floors_zeros_and_renormalises() -> None:
    m = DirichletDetectorModel(alphas=_alphas3())
    prior = np.array([0.3, 0.3, 0.4])
    raw = np.array([4.0, 0.0, 1.0])  # unnormalised, with an exact zero
    floored = np.maximum(raw / raw.sum(), CONFIDENCE_FLOOR)
    floored /= floored.sum()
    want = _bayes_by_scipy(_alphas3(), prior, floored)
    np.testing.assert_allclose(m.update(prior, raw), want, rtol=1e-10)
    np.testing.assert_allclose(m.update(prior, 7.0 * raw), want, rtol=1e-10)
    np.testing.assert_allclose(normalise_confidences(np.zeros(3)), np.full(3, 1 / 3))


@given(
    alphas=hnp.arrays(np.float64, (4, 4), elements=st.floats(0.05, 50.0)),
    prior=hnp.arrays(np.float64, 4, elements=st.floats(0.0, 1.0)).filter(lambda p: p.sum() > 1e-3),
    L=hnp.arrays(np.float64, 4, elements=st.one_of(st.just(0.0), st.floats(0.0, 10.0))),
)
def test_posterior_is_a_distribution(alphas, prior, L) -> None:
    post = DirichletDetectorModel(alphas=alphas).update(prior, L)
    assert np.all(np.isfinite(post))
    assert np.all(post >= 0.0)
    assert np.isclose(post.sum(), 1.0)
    # A class with zero prior stays impossible.
    assert np.all(post[prior == 0.0] == 0.0)


def test_fit_recovers_known_alphas() -> None:
    truth = DirichletDetectorModel(alphas=_alphas3())
    rng = np.random.default_rng(20260513)
    n = 3000
    L = np.vstack([truth.sample(c, rng=rng, size=n) for c in range(3)])
    labels = np.repeat(np.arange(3), n)
    order = rng.permutation(3 * n)  # the fit must not rely on sorted labels
    fitted = DirichletDetectorModel.fit(L[order], labels[order])
    # Standard errors of a Dirichlet MLE at n = 3000 are a few percent.
    np.testing.assert_allclose(fitted.alphas, truth.alphas, rtol=0.1)
    # The fitted model explains held-out data about as well as the truth.
    Lt = truth.sample(1, rng=rng, size=500)
    ll_fit = np.mean([fitted.log_likelihood(x)[1] for x in Lt])
    ll_true = np.mean([truth.log_likelihood(x)[1] for x in Lt])
    assert abs(ll_fit - ll_true) < 0.05


def test_fit_is_the_maximum_of_the_likelihood() -> None:
    """Against a generic optimiser of the summed scipy Dirichlet log-pdf (independent MLE)."""
    rng = np.random.default_rng(8)
    truth = DirichletDetectorModel(alphas=_alphas3())
    L = truth.sample(2, rng=rng, size=150)
    L = np.vstack([L, truth.sample(0, rng=rng, size=5), truth.sample(1, rng=rng, size=5)])
    labels = np.repeat([2, 0, 1], [150, 5, 5])
    fitted = DirichletDetectorModel.fit(L, labels)

    def nll(log_a: np.ndarray) -> float:
        return -float(np.sum(stats.dirichlet.logpdf(L[:150].T, np.exp(log_a))))  # (C, N) input

    best = optimize.minimize(nll, np.zeros(3), method="Nelder-Mead",
                             options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 20000})
    np.testing.assert_allclose(fitted.alphas[2], np.exp(best.x), rtol=1e-4)
    assert nll(np.log(fitted.alphas[2])) <= best.fun + 1e-8


def test_fit_of_a_symmetric_detector() -> None:
    truth = DirichletDetectorModel.symmetric(2, true_class_alpha=4.0)
    rng = np.random.default_rng(7)
    L = np.vstack([truth.sample(c, rng=rng, size=4000) for c in range(2)])
    fitted = DirichletDetectorModel.fit(L, np.repeat([0, 1], 4000))
    np.testing.assert_allclose(fitted.alphas, truth.alphas, rtol=0.08)


def test_repeated_confident_detections_converge_to_true_class() -> None:
    m = DirichletDetectorModel.symmetric(5)
    p = np.full(5, 0.2)
    history = []
    for _ in range(80):
        p = m.update(p, [0.02, 0.02, 0.9, 0.04, 0.02])
        history.append(p[2])
    assert np.all(np.diff(history) > 0.0)
    assert p[2] > 0.99
    # And far beyond, log space keeps it finite (no 0/0).
    for _ in range(5000):
        p = m.update(p, [1e-9, 0.0, 1.0, 0.0, 0.0])
    assert np.all(np.isfinite(p)) and p[2] == pytest.approx(1.0)


def test_sampled_detections_from_an_informative_model_identify_the_class() -> None:
    m = DirichletDetectorModel(alphas=_alphas3())
    rng = np.random.default_rng(3)
    for true_class in range(3):
        p = np.full(3, 1 / 3)
        for L in m.sample(true_class, rng=rng, size=60):
            p = m.update(p, L)
        assert p.argmax() == true_class and p[true_class] > 0.99


def test_sample_moments_and_determinism() -> None:
    m = DirichletDetectorModel(alphas=_alphas3())
    draws = m.sample(2, rng=np.random.default_rng(11), size=20000)
    assert draws.shape == (20000, 3)
    np.testing.assert_allclose(draws.sum(axis=1), 1.0)
    a = _alphas3()[2]
    np.testing.assert_allclose(draws.mean(axis=0), a / a.sum(), atol=0.005)
    one = m.sample(0, rng=np.random.default_rng(5))
    assert one.shape == (3,)
    assert np.array_equal(one, m.sample(0, rng=np.random.default_rng(5)))


def test_equality() -> None:
    assert DirichletDetectorModel.symmetric(3) == DirichletDetectorModel(alphas=np.ones((3, 3)) + 0.1 * np.eye(3))
    assert DirichletDetectorModel.symmetric(3) != DirichletDetectorModel.symmetric(3, 2.0)


@pytest.mark.parametrize(
    ("alphas", "match"),
    [
        (np.ones((2, 3)), r"alphas must have shape \(C, C\)"),
        (np.ones(3), r"alphas must have shape \(N, N\)"),
        ([[1.0, 0.0], [1.0, 1.0]], "alphas must be > 0"),
        ([[1.0, np.nan], [1.0, 1.0]], "alphas must be finite"),
    ],
)
def test_bad_alphas(alphas, match) -> None:
    with pytest.raises(ValueError, match=match):
        DirichletDetectorModel(alphas=alphas)


def test_bad_arguments() -> None:
    m = DirichletDetectorModel.symmetric(3)
    with pytest.raises(ValueError, match=r"confidences must be >= 0, got \[0.5, -0.1, 0.6\]"):
        m.update([1 / 3] * 3, [0.5, -0.1, 0.6])
    with pytest.raises(ValueError, match="confidences must have length 3 .* got length 2"):
        m.log_likelihood([0.5, 0.5])
    with pytest.raises(ValueError, match="confidences must be finite"):
        m.log_likelihood([0.5, np.nan, 0.5])
    with pytest.raises(ValueError, match="prior must be >= 0 with a positive sum"):
        m.update([0.0, 0.0, 0.0], [0.3, 0.3, 0.4])
    with pytest.raises(ValueError, match=r"true_class must lie in \[0, 3\), got 3"):
        m.sample(3, rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator"):
        m.sample(0, rng=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_classes must be >= 1, got 0"):
        DirichletDetectorModel.symmetric(0)
    with pytest.raises(ValueError, match="true_class_alpha must be > 0, got -1.0"):
        DirichletDetectorModel.symmetric(2, -1.0)


def test_bad_fit_inputs() -> None:
    rng = np.random.default_rng(0)
    L = DirichletDetectorModel.symmetric(3, 3.0).sample(0, rng=rng, size=10)
    with pytest.raises(ValueError, match="labels must give class 2 at least two distinct"):
        DirichletDetectorModel.fit(L, np.array([0] * 5 + [1] * 5))
    with pytest.raises(ValueError, match=r"labels must lie in \[0, 3\), got 5"):
        DirichletDetectorModel.fit(L, np.array([0, 1, 2] * 3 + [5]))
    with pytest.raises(ValueError, match=r"labels must have shape \(10,\), got shape \(9,\)"):
        DirichletDetectorModel.fit(L, np.zeros(9, dtype=int))
    with pytest.raises(TypeError, match="labels must be integers"):
        DirichletDetectorModel.fit(L, np.zeros(10))
    same = np.tile([0.5, 0.3, 0.2], (6, 1))
    with pytest.raises(ValueError, match="labels must give class 0 at least two distinct"):
        DirichletDetectorModel.fit(same, np.array([0, 0, 1, 1, 2, 2]))
