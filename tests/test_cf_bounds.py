"""CF cell bounds of the results' bin coordinates: ``radius_bin``/``radius_mean``, ``r``,
``theta``, ``x``, ``y`` name ``<dim>_bounds`` (dim, nv = 2) holding the bins' edges, in one
run and pooled runs, through a NetCDF round trip; results without them (written before)
still validate; a broken ``bounds`` is refused."""

import numpy as np
import pytest
import xarray as xr

from polyshear import schema, synthetic
from polyshear.analysis import AnalysisOptions, FieldGrid, analyze
from polyshear.errors import InputError

OPTIONS = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6),
                          reference_ranges=((2.0, 2.8),), radius_bins=(0.5, 0.8, 1.2, 1.8, 2.8, 4.0),
                          far_offset=2.0, far_max=8.0, n_blocks=3, chunk_windows=2)
DIMS = ("radius_bin", "r", "theta", "x", "y")


def trajectory(seed):
    ds = synthetic.synthetic_trajectory(n=150, n_frames=7, alpha=5.0, a2=-0.01, n_sources=3, noise=0.01, seed=seed)
    ds.attrs["seed"] = seed
    return ds


@pytest.fixture(scope="module")
def res():
    return analyze(trajectory(31), OPTIONS, num_workers=1)


@pytest.fixture(scope="module")
def pooled():
    return analyze([trajectory(31), trajectory(32)], OPTIONS, num_workers=1)


def check_bounds(ds):
    for dim in DIMS:
        name = f"{dim}_bounds"
        assert ds[dim].attrs["bounds"] == name and name in ds.coords
        b = ds[name]
        assert b.dims == (dim, "nv") and b.sizes["nv"] == 2
        np.testing.assert_array_equal(b.values[:, 0], ds[f"{dim}_lower"].values)
        np.testing.assert_array_equal(b.values[:, 1], ds[f"{dim}_upper"].values)
        np.testing.assert_array_equal(b.values[1:, 0], b.values[:-1, 1])  # contiguous cells
        assert np.all((b.values[:, 0] <= ds[dim].values) & (ds[dim].values <= b.values[:, 1]))
    assert ds.radius_mean.attrs["bounds"] == "radius_bin_bounds"
    mean, b = ds.radius_mean.values, ds.radius_bin_bounds.values
    ok = np.isfinite(mean)
    assert ok.any() and np.all((b[ok, 0] <= mean[ok]) & (mean[ok] <= b[ok, 1]))


def test_one_run_and_pooled_runs_carry_bounds(res, pooled):
    check_bounds(res)
    check_bounds(pooled)
    assert not [v for v in pooled.data_vars if v.startswith(tuple(f"{d}_bounds" for d in DIMS))]


def test_bounds_survive_netcdf_and_validate(res, tmp_path):
    res.to_netcdf(tmp_path / "res.nc")
    with xr.open_dataset(tmp_path / "res.nc") as back:
        schema.validate(back, "results")
        check_bounds(back)


def test_results_written_before_the_bounds_still_validate(res):
    old = res.drop_vars([f"{d}_bounds" for d in DIMS]).copy()  # own variables: res keeps its attributes
    for var in (*DIMS, "radius_mean"):
        old[var].attrs = {k: v for k, v in old[var].attrs.items() if k != "bounds"}
    schema.validate(old, "results")


def test_broken_bounds_are_refused(res):
    dangling = res.drop_vars("r_bounds")
    with pytest.raises(InputError, match="'r' names bounds 'r_bounds', which is missing"):
        schema.validate(dangling, "results")
    flipped = res.copy()
    flipped["theta_bounds"] = (("theta", "nv"), res.theta_bounds.values[:, ::-1], res.theta_bounds.attrs)
    with pytest.raises(InputError, match="lower edge above its upper edge"):
        schema.validate(flipped, "results")
