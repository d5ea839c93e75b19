"""The per-class mobility table and the existence prior of remembered objects (#17)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from semsearch.mapping.mobility import (
    DAY,
    DEFAULT_MOBILITY_RATES,
    DEFAULT_RATE,
    MobilityModel,
    existence_prior,
)


@given(st.floats(0.0, 1e-2), st.floats(0.0, 1e7))
def test_existence_prior_is_the_poisson_survival_probability(rate, dt):
    p = existence_prior(rate, dt)
    assert p == pytest.approx(math.exp(-rate * dt), rel=1e-12, abs=0.0)
    assert 0.0 <= p <= 1.0


@given(st.floats(1e-9, 1e-3), st.floats(0.0, 1e6), st.floats(0.0, 1e6))
def test_existence_falls_with_time_and_halves_at_the_half_life(rate, dt, extra):
    assert existence_prior(rate, dt + extra) <= existence_prior(rate, dt)
    assert existence_prior(rate, math.log(2.0) / rate) == pytest.approx(0.5)


def test_negative_age_counts_as_just_seen():
    assert existence_prior(1.0, -5.0) == 1.0


def test_fixtures_outlast_furniture_which_outlasts_small_objects():
    r = DEFAULT_MOBILITY_RATES
    assert r["Toilet"] < r["Sofa"] < r["Towel"] < r["Laptop"]
    assert r["Television"] == r["Sofa"]  # the TV stays
    m = MobilityModel.default()
    assert m.existence("Television", DAY) > 0.99 and m.existence("Laptop", DAY) < 0.2
    assert m.rate("NoSuchClass") == DEFAULT_RATE


def test_rates_are_user_settable():
    m = MobilityModel.default(rates={"Television": 1.0 / DAY, "Robot": 0.0})
    assert m.existence("Television", DAY) == pytest.approx(math.exp(-1.0))
    assert m.existence("Robot", 1e9) == 1.0
    assert m.rate("Laptop") == DEFAULT_MOBILITY_RATES["Laptop"]
    own = MobilityModel(rates={"Laptop": 2e-5}, default_rate=0.0)
    assert own.rate("Sofa") == 0.0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"rates": {"Laptop": -1.0}}, ValueError, r"rates\['Laptop'\] must be a finite rate >= 0"),
        ({"rates": {"Laptop": math.inf}}, ValueError, "must be a finite rate"),
        ({"rates": {"Laptop": "fast"}}, TypeError, r"rates\['Laptop'\] must be a number"),
        ({"rates": {3: 1.0}}, TypeError, "rates keys must be class names"),
        ({"rates": [("Laptop", 1.0)]}, TypeError, "rates must be a mapping"),
        ({"default_rate": -2.0}, ValueError, "default_rate must be a finite rate >= 0"),
    ],
)
def test_bad_tables_name_the_field(kwargs, error, match):
    with pytest.raises(error, match=match):
        MobilityModel(**kwargs)


def test_bad_ages_name_the_field():
    with pytest.raises(ValueError, match="dt must be a finite time"):
        existence_prior(1e-5, math.nan)
    with pytest.raises(TypeError, match="rate must be a number"):
        existence_prior(None, 1.0)
