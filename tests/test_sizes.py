import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import sizes
from polyshear.errors import InputError

# DESIGN §1 table: alpha -> (delta, r_min, r_max, <R^2>)
TABLE = {
    2: (0.199, 0.705, 1.410, 1.039),
    3: (0.311, 0.593, 1.778, 1.097),
    4: (0.385, 0.543, 2.171, 1.148),
    5: (0.433, 0.519, 2.597, 1.188),
    10: (0.498, 0.500, 5.003, 1.248),
}


@pytest.mark.parametrize("alpha", sorted(TABLE))
def test_exponential_moments_match_design_table(alpha):
    m = sizes.moments("exponential", alpha)
    assert [round(m[k], 3) for k in ("delta", "r_min", "r_max", "mean_r2")] == list(TABLE[alpha])


def test_bidisperse_moments():
    m = sizes.moments("bidisperse")
    assert [round(m[k], 3) for k in ("delta", "r_min", "r_max", "mean_r2")] == [0.167, 0.833, 1.167, 1.028]


@pytest.mark.parametrize("alpha", sorted(TABLE))
def test_sampled_polydispersity_agrees_with_analytic(alpha):
    r = sizes.sample(400_000, "exponential", alpha, np.random.default_rng(1))
    assert sizes.polydispersity(r) == pytest.approx(sizes.moments("exponential", alpha)["delta"], abs=3e-3)


def test_fraction_above_1p7_at_alpha10_is_about_nine_percent():
    assert 1 - sizes.cdf(1.7, "exponential", 10) == pytest.approx(0.09, abs=0.005)


@given(alpha=st.floats(1.0, 30.0), n=st.integers(2, 500), seed=st.integers(0, 2**32 - 1))
def test_samples_have_unit_mean_and_stay_in_support(alpha, n, seed):
    r = sizes.sample(n, "exponential", alpha, np.random.default_rng(seed))
    assert r.mean() == pytest.approx(1.0, rel=1e-12)
    # rescaling to unit mean moves the support by the sample's mean error only
    assert r.max() / r.min() <= alpha * (1 + 1e-9)


@given(n=st.integers(2, 300), seed=st.integers(0, 1000))
def test_bidisperse_has_equal_numbers_in_ratio(n, seed):
    r = sizes.sample(n, "bidisperse", 1.0, np.random.default_rng(seed))
    values = np.unique(np.round(r, 12))
    assert len(values) == 2 and values[1] / values[0] == pytest.approx(1.4)
    assert np.sum(r == r.min()) == n // 2


def test_cdf_monotone_and_bounded():
    x = np.linspace(0, 6, 200)
    c = sizes.cdf(x, "exponential", 10)
    assert np.all(np.diff(c) >= 0) and c[0] == 0 and c[-1] == 1


@pytest.mark.parametrize("alpha", [0.5, math.nan, math.inf, -1])
def test_bad_alpha_refused(alpha):
    with pytest.raises(InputError, match="alpha"):
        sizes.sample(10, "exponential", alpha, np.random.default_rng(0))


def test_unknown_distribution_refused():
    with pytest.raises(ValueError, match="unknown distribution"):
        sizes.moments("gaussian")
