"""The BLAS-free fits against NumPy's LAPACK ones, and their bits under other BLAS kernels."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from polyshear.analysis import fits, lstsq


@st.composite
def weighted_points(draw, min_points=3, max_points=14):
    """Distinct radii in [0.3, 4] (at least 0.01 apart), values and positive weights."""
    n = draw(st.integers(min_points, max_points))
    steps = draw(st.lists(st.floats(0.01, 0.5), min_size=n, max_size=n))
    x = 0.3 + np.cumsum(steps)
    y = np.array(draw(st.lists(st.floats(-1e-3, 1e-3, allow_nan=False), min_size=n, max_size=n)))
    w = np.array(draw(st.lists(st.floats(0.1, 10.0), min_size=n, max_size=n)))
    return x, y, w


@given(points=weighted_points(), deg=st.integers(0, 2))
def test_polyfit_agrees_with_numpys(points, deg):
    x, y, w = points
    ours = lstsq.polyfit(x, y, deg, w=w)
    theirs = np.polyfit(x, y, deg, w=w)
    scale = np.abs(y).max() + 1e-300
    np.testing.assert_allclose(ours, theirs, rtol=1e-8, atol=1e-9 * scale)


@given(points=weighted_points(min_points=2))
def test_solve_and_its_normal_inverse_agree_with_lapack(points):
    x, y, w = points
    a = np.column_stack([np.log(x), np.ones_like(x)]) * w[:, None]
    coef, r = lstsq.solve(a, y * w)
    np.testing.assert_allclose(coef, np.linalg.lstsq(a, y * w, rcond=None)[0], rtol=1e-8,
                               atol=1e-9 * (np.abs(y).max() + 1e-300))
    np.testing.assert_allclose(lstsq.normal_inverse(r), np.linalg.inv(a.T @ a), rtol=1e-8)


@given(r1=st.floats(-5, 5), r2=st.floats(-5, 5), lead=st.floats(0.1, 10) | st.floats(-10, -0.1))
def test_quadratic_roots_are_numpys(r1, r2, lead):
    # a double or near-double root (|r1 - r2| up to ~1e-8, the square root of the rounding)
    # is real for one method and a complex pair for the other, equally right: left out
    assume(abs(r1 - r2) > 1e-4)
    coef = lead * np.poly([r1, r2])
    ours = lstsq.real_roots(coef)
    theirs = np.sort(np.real(np.roots(coef)[np.abs(np.imag(np.roots(coef))) < 1e-12]))
    assert ours.size == theirs.size
    np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=1e-6)


def test_a_parabola_without_real_roots_has_none():
    assert lstsq.real_roots([1.0, 0.0, 1.0]).size == 0
    assert lstsq.real_roots([2.0, -4.0]).tolist() == [2.0]


def test_dependent_columns_give_nan_not_an_error():
    coef, _ = lstsq.solve(np.array([[1.0, 2.0], [2.0, 4.0], [3.0, 6.0]]), np.array([1.0, 2.0, 3.0]))
    assert np.isnan(coef).all()
    rstar, _, reason = fits.zero_crossing(np.array([1.0, 1.0, 1.0]), np.array([0.1, -0.1, 0.0]))
    assert np.isnan(rstar) and "degenerate" in reason


CHILD = """
import hashlib, sys
import numpy as np
from polyshear.analysis import fits
rng = np.random.default_rng(4)
r = np.sort(rng.uniform(0.3, 4.0, 12))
a2 = 1e-4 * (1.7 - r) + 1e-5 * rng.normal(size=12)
msd = 1e-3 * r ** -0.2 * (1 + 0.01 * rng.normal(size=12))
out = [fits.rstar_count_weighted(r, a2, rng.integers(5, 500, 12))[:2], fits.power_law(r, msd, 0.01 * msd)]
print(hashlib.sha256(np.concatenate([np.ravel(np.hstack(x)) for x in out]).tobytes()).hexdigest())
"""


@pytest.mark.parametrize("kernels", [("Haswell", "Prescott"), ("Zen", "Sandybridge")])
def test_the_fits_bits_do_not_depend_on_the_blas_kernels(kernels):
    """NumPy's lstsq gave other last bits under these OpenBLAS kernels (docs/performance.md,
    "Bit identity"); the fits here must not. Where NumPy's BLAS is not OpenBLAS the
    variable is ignored and both runs are alike."""
    import os

    digests = {subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True,
                              env={**os.environ, "OPENBLAS_CORETYPE": k}).stdout for k in kernels}
    assert len(digests) == 1
