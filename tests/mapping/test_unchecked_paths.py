"""The object map's internal, unchecked paths give what the checked public ones give, bit for bit.

Validation happens once at the boundary (Detection, Observation, the public functions);
inside ObjectMap.update the beliefs it made itself skip the checks (issue 15).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from semsearch.mapping.detector import DirichletDetectorModel, normalise_confidences
from semsearch.mapping.objects import MapObject, _chi2_2dof, _class_update, _trusted_object

confidences = st.integers(2, 6).flatmap(
    lambda c: hnp.arrays(np.float64, (c,), elements=st.floats(0.0, 10.0))
)


@given(confidences, st.floats(1.05, 20.0), st.integers(0, 2**32 - 1))
def test_unchecked_class_update_equals_update(conf, alpha, seed):
    model = DirichletDetectorModel.symmetric(conf.size, alpha)
    prior = np.random.default_rng(seed).dirichlet(np.ones(conf.size))
    want = model.update(prior, conf)
    got = model._update_unchecked(prior, conf)
    assert got.tobytes() == want.tobytes()
    assert _class_update(model, prior, conf).tobytes() == want.tobytes()
    # the cached normaliser and transposed alphas give log_likelihood's numbers, bit for bit
    ll = model.log_likelihood(conf)
    assert model._log_likelihood_unchecked(conf).tobytes() == ll.tobytes()
    assert _class_update(model, prior, conf, ll).tobytes() == want.tobytes()


def test_class_update_respects_a_subclass_that_overrides_update():
    class Tempered(DirichletDetectorModel):
        def update(self, prior, confidences):
            return np.full(self.n_classes, 1.0 / self.n_classes)

    base = DirichletDetectorModel.symmetric(3, 5.0)
    model = Tempered(alphas=np.asarray(base.alphas))
    out = _class_update(model, np.array([0.2, 0.3, 0.5]), np.array([1.0, 0.0, 0.0]))
    assert out.tolist() == [1 / 3] * 3


@given(
    st.integers(0, 1000),
    hnp.arrays(np.float64, (2,), elements=st.floats(-50, 50)),
    st.floats(1e-4, 4.0), st.floats(1e-4, 4.0), st.floats(-0.99, 0.99),
    st.floats(-1e-9, 1e-9),
    st.integers(2, 6).flatmap(lambda c: hnp.arrays(np.float64, (c,), elements=st.floats(0.01, 1.0))),
    st.booleans(), st.integers(0, 5), st.integers(0, 9), st.floats(0.0, 1e4),
)
def test_trusted_object_equals_the_checked_constructor(oid, mean, sx, sy, rho, skew, w, exact,
                                                       room, n_obs, seen):
    off = rho * np.sqrt(sx * sy)
    cov = np.array([[sx, off], [off + skew * off, sy]])  # as the EKF leaves it: nearly symmetric
    probs = w / w.sum() if exact else w / (w.sum() * (1.0 + 1e-9))  # renormalised or not
    kw = dict(id=oid, mean=mean, cov=cov, class_probs=probs, room_id=room, n_observations=n_obs,
              last_seen=seen)
    want = MapObject(**kw)
    got = _trusted_object(**kw)
    assert got == want
    for name in ("mean", "cov", "class_probs"):
        a, b = getattr(got, name), getattr(want, name)
        assert a.tobytes() == b.tobytes() and a.dtype == b.dtype and not a.flags.writeable
    assert type(got.id) is int and type(got.last_seen) is float
    assert not np.shares_memory(got.mean, mean)


@pytest.mark.parametrize("p", [0.0, 1e-9, 0.5, 0.9, 0.95, 0.99, 0.999, 0.99999, 1.0 - 1e-12, 1.0])
def test_chi2_quantile_equals_scipy_stats(p):
    from scipy.stats import chi2

    assert _chi2_2dof(p) == float(chi2.ppf(p, df=2))


def test_normalise_confidences_still_checks_at_the_boundary():
    with pytest.raises(ValueError, match="confidences must be >= 0"):
        normalise_confidences([0.5, -0.1])
    with pytest.raises(ValueError, match="confidences must have length 3"):
        normalise_confidences([0.5, 0.5], 3)
    model = DirichletDetectorModel.symmetric(2, 3.0)
    with pytest.raises(ValueError, match="prior must be >= 0"):
        model.update([-1.0, 2.0], [0.5, 0.5])
    with pytest.raises(ValueError, match=r"confidences must have shape \(2,\)"):
        model.update([0.5, 0.5], [[0.5, 0.5]])
