import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import synthetic
from polyshear.analysis import nonaffine
from polyshear.errors import InputError

L = 12.0


def _trajectory(strain0, increments, seed=0, n=20, record_every=0.005):
    rng = np.random.default_rng(seed)
    u0 = rng.random((n, 2)) * L
    strain = strain0 + record_every * np.arange(increments.shape[0] + 1)
    u = synthetic.integrate(u0, strain, increments)
    return synthetic.from_unwrapped(u, strain, np.ones(n), L), u


@given(strain0=st.floats(0, 40), frames=st.integers(2, 6), scale=st.floats(0, 3), seed=st.integers(0, 999))
def test_wrapped_trajectory_gives_the_unwrapped_truth_at_any_strain(strain0, frames, scale, seed):
    # large increments make disks cross the Lees–Edwards boundary, often several times
    rng = np.random.default_rng(seed)
    inc = rng.normal(scale=scale, size=(frames, 20, 2))
    ds, _ = _trajectory(strain0, inc, seed)
    na = nonaffine.nonaffine_displacement(ds).values
    np.testing.assert_allclose(na, inc, atol=1e-8)


@given(strain0=st.floats(0, 40), k=st.integers(1, 3))
def test_pure_affine_motion_has_zero_nonaffine_displacement(strain0, k):
    ds, _ = _trajectory(strain0, np.zeros((6, 20, 2)))
    na = nonaffine.nonaffine_displacement(ds, window=0.005 * k).values
    np.testing.assert_allclose(na, 0.0, atol=1e-8)


def test_longer_windows_add_increments_and_mid_y_differs_by_half_dgamma_dy():
    rng = np.random.default_rng(3)
    inc = rng.normal(scale=0.3, size=(4, 20, 2))
    ds, u = _trajectory(1.3, inc)
    start = nonaffine.nonaffine_displacement(ds, window=0.01).values
    mid = nonaffine.nonaffine_displacement(ds, window=0.01, affine_y="mid").values
    dy = u[2::2, :, 1] - u[0:-1:2, :, 1]
    np.testing.assert_allclose(start - mid, np.stack([0.5 * 0.01 * dy, 0 * dy], axis=-1), atol=1e-9)
    # over two frames the start-y form picks up Δγ₂ Δy₁ beyond the increments
    expected = inc[0] + inc[1]
    expected[:, 0] += 0.005 * inc[0][:, 1]
    np.testing.assert_allclose(start[0], expected, atol=1e-9)


@pytest.mark.parametrize("window", [0.0075, 0.012, -0.005, 0.0, float("nan")])
def test_windows_that_are_not_multiples_of_the_frame_spacing_are_refused(window):
    with pytest.raises(InputError, match="window"):
        nonaffine.window_frames(20, 0.005, window)


def test_window_longer_than_the_trajectory_is_refused():
    with pytest.raises(InputError, match="does not fit"):
        nonaffine.window_frames(3, 0.005, 0.015)


def test_lazy_dask_result_equals_in_memory():
    rng = np.random.default_rng(1)
    ds, _ = _trajectory(0.7, rng.normal(size=(5, 20, 2)))
    lazy = nonaffine.nonaffine_displacement(ds.chunk({"frame": 2}))
    assert lazy.chunks is not None
    np.testing.assert_array_equal(lazy.values, nonaffine.nonaffine_displacement(ds).values)


def test_nonaffine_of_an_opened_file_with_indexed_strain(tmp_path):
    """strain, time and step are indexed coordinates of frame in an opened trajectory."""
    from polyshear.synthetic import synthetic_trajectory
    from polyshear.trajectory import open_trajectory

    traj = synthetic_trajectory(n=50, n_frames=5, noise=0.01, seed=1)
    traj.to_netcdf(tmp_path / "t.nc")
    with open_trajectory(tmp_path / "t.nc") as ds:
        assert "strain" in ds.indexes
        na = ds.polyshear.nonaffine(window=0.005)
        assert na.sizes["window"] == 4
        np.testing.assert_array_equal(na.values, traj.polyshear.nonaffine(window=0.005).values)
