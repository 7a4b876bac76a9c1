"""Trajectories and results behave like ordinary xarray data (schema version 2), and files
of the version-1 layout are upgraded when opened."""

from __future__ import annotations

import warnings

import dask
import matplotlib
import numpy as np
import pytest
import xarray as xr

matplotlib.use("Agg")

from polyshear import schema  # noqa: E402
from polyshear.analysis import AnalysisOptions, FieldGrid, analyze  # noqa: E402
from polyshear.synthetic import synthetic_trajectory  # noqa: E402
from polyshear.trajectory import open_trajectory  # noqa: E402

FRAME_COORDS = ("step", "strain", "time")
SMALL = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6),
                        reference_ranges=((1.5, 5.0),), radius_bins=5, far_offset=2.0, far_max=8.0, n_blocks=3)


@pytest.fixture(scope="module")
def path(tmp_path_factory):
    p = tmp_path_factory.mktemp("idioms") / "t.nc"
    # stored in chunks of 4 frames, as the simulator stores chunks of frames
    synthetic_trajectory(n=300, n_frames=13, a2=-0.01, n_sources=4, noise=0.01, seed=4).to_netcdf(
        p, encoding={"position": {"chunksizes": (4, 300, 2)}, "image": {"chunksizes": (4, 300, 2)}})
    return p


def test_plain_xarray_reads_the_coordinates(path):
    with xr.open_dataset(path) as ds:
        assert set(FRAME_COORDS) | {"radius"} <= set(ds.coords)
        assert "position" in ds.data_vars and "radius" not in ds.data_vars


def test_sel_plot_groupby_where(path):
    with open_trajectory(path, chunks={"frame": 3}) as ds:
        assert isinstance(ds["radius"].data, np.ndarray)  # eager
        picked = ds.sel(strain=0.222, method="nearest")
        assert picked["frame"].item() == 4 and isinstance(picked["position"].data, dask.array.Array)
        assert ds.sel(step=ds["step"].values[2])["frame"].item() == 2
        line = ds.position.isel(particle=0).sel(spatial="x").plot(x="strain")
        assert line[0].axes.get_xlabel().startswith("shear strain")
        edges = [0, 1, 2, 20]
        binned = ds.position.groupby_bins("radius", edges).mean()
        assert isinstance(binned.data, dask.array.Array)
        want = [ds.position.values[:, (ds.radius.values > lo) & (ds.radius.values <= hi)].mean(axis=1)
                for lo, hi in zip(edges[:-1], edges[1:])]
        np.testing.assert_allclose(binned.transpose("radius_bins", ...).values, want)
        big = ds.where(ds.radius > 2, drop=True)
        assert isinstance(big["position"].data, dask.array.Array)
        assert big.sizes["particle"] == int((ds.radius > 2).sum())


def test_no_warning_for_chunks_that_split_the_stored_ones(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with open_trajectory(path, chunks={"frame": 3}) as ds:
            assert ds["position"].data.chunks[0][0] == 3


def test_results_plot_against_radius_mean(path):
    with open_trajectory(path) as ds:
        res = analyze(ds, SMALL)
    for name in ("radius_mean", "disk_count", "reference_radius_mean", "reference_disk_count"):
        assert name in res.coords
    line = res.msd.plot(x="radius_mean")
    assert line[0].axes.get_xlabel().startswith("mean radius")
    assert res["x"].attrs["axis"] == "X" and len(res["msd"].attrs["long_name"]) < 30


def old_layout(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` as version 1 stored it: data variables instead of coordinates, the old tag."""
    old = ds.reset_coords([c for c in schema.coordinate_names("trajectory") if c in ds.coords])
    for var in old.variables.values():
        var.attrs.pop("description", None)
        var.encoding.pop("coordinates", None)  # version 1 files had no CF coordinates attribute
    old.attrs["schema"] = "polyshear-trajectory/1"
    return old


def test_a_version_1_file_is_upgraded(path, tmp_path):
    with xr.open_dataset(path) as ds:
        old_layout(ds.load()).to_netcdf(tmp_path / "v1.nc")
    with xr.open_dataset(tmp_path / "v1.nc") as raw:
        assert "strain" in raw.data_vars and raw.attrs["schema"].endswith("/1")
    with open_trajectory(tmp_path / "v1.nc") as old, open_trajectory(path) as new:
        assert old.attrs["schema"] == schema.schema_tag("trajectory") and old.attrs["upgraded_from"].endswith("/1")
        assert set(old.coords) == set(new.coords)
        xr.testing.assert_identical(old.drop_attrs(), new.drop_attrs())
        assert old["strain"].attrs["long_name"] == new["strain"].attrs["long_name"]
        assert old.sel(strain=0.21, method="nearest")["frame"].item() == 2
