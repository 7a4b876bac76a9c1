import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import synthetic
from polyshear.analysis import d2min as d2
from polyshear.errors import InputError

L = 30.0
matrices = st.tuples(*[st.floats(-0.3, 0.3)] * 4).map(lambda t: np.array(t).reshape(2, 2))


def _cluster(seed, n=80):
    """Disks in the middle of a large box, so no neighbour pair crosses the boundary."""
    rng = np.random.default_rng(seed)
    return L / 4 + rng.random((n, 2)) * L / 2, 0.6 + rng.random(n)


@given(seed=st.integers(0, 10_000), a=matrices, t=st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
def test_d2min_is_zero_for_any_affine_deformation(seed, a, t):
    pos, radius = _cluster(seed)
    disp = pos @ a.T + np.array(t)
    val, n = d2.d2min_frame(pos, disp, radius, L, 0.0, factor=1.5)
    assert np.all(np.isnan(val[n < 3]))
    np.testing.assert_allclose(val[n >= 3], 0.0, atol=1e-20 + 1e-18 * np.abs(disp).max() ** 2)


@given(seed=st.integers(0, 10_000), shift=st.floats(0, L, exclude_max=True), factor=st.floats(1.0, 2.0))
def test_d2min_matches_the_numpy_reference(seed, shift, factor):
    rng = np.random.default_rng(seed)
    pos = rng.random((70, 2)) * L
    radius = 0.8 + rng.random(70) * 2
    disp = rng.normal(scale=0.1, size=(70, 2))
    fast, _ = d2.d2min_frame(pos, disp, radius, L, shift, factor)
    slow = d2.d2min_reference(pos, disp, radius, L, shift, factor)
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(slow))
    np.testing.assert_allclose(fast[~np.isnan(fast)], slow[~np.isnan(slow)], rtol=1e-8, atol=1e-14)


def test_d2min_of_a_trajectory_is_zero_under_pure_shear_at_any_strain():
    ds = synthetic.synthetic_trajectory(n=120, n_frames=4, first_strain=7.3)
    vals = d2.d2min_windows(ds).values
    np.testing.assert_allclose(vals[np.isfinite(vals)], 0.0, atol=1e-16)
    assert np.isfinite(vals).mean() > 0.3


def test_a_factor_out_of_range_is_refused():
    pos, radius = _cluster(0, 5)
    with pytest.raises(InputError, match="factor"):
        d2.d2min_frame(pos, pos * 0, radius, L, 0.0, factor=0.0)


def test_d2min_reads_the_frames_in_one_compute(tmp_path):
    """One round trip per group of windows, not one per window (a dask.distributed client
    pays for every round trip)."""
    from dask.callbacks import Callback

    from polyshear.synthetic import synthetic_trajectory
    from polyshear.trajectory import open_trajectory

    path = tmp_path / "t.nc"
    synthetic_trajectory(n=200, n_frames=9, noise=0.01, seed=2).to_netcdf(path)

    class Count(Callback):
        n = 0

        def _start(self, dsk):
            Count.n += 1

    with open_trajectory(path, chunks={"frame": 2}) as ds:
        eager = ds.compute()  # a loaded copy; ds stays lazy
        with Count():
            lazy = ds.polyshear.d2min()
    assert lazy.sizes["window"] == 8 and Count.n == 1
    np.testing.assert_array_equal(lazy.values, eager.polyshear.d2min().values)
