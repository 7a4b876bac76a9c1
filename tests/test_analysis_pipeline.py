import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import polyshear
from polyshear import schema
from polyshear.analysis import AnalysisOptions, FieldGrid, analyze, rstar_versus_delta
from polyshear.errors import InputError
from polyshear.synthetic import synthetic_trajectory

GRID = FieldGrid(r_max=10.0, n_r=10, n_theta=12, xy_extent=6.0, n_xy=6)
OPTS = dict(grid=GRID, reference_ranges=((2.0, 2.8),), radius_bins=6, far_offset=2.0, far_max=10.0, n_blocks=3)


@pytest.fixture(scope="module")
def traj():
    return synthetic_trajectory(n=300, n_frames=13, a2=-0.01, n_sources=4, noise=0.01, first_strain=0.95, seed=4)


@settings(max_examples=6)
@given(frame_chunk=st.integers(1, 13), chunk_windows=st.integers(1, 12))
def test_dask_result_equals_in_memory_for_any_chunking(traj, frame_chunk, chunk_windows):
    ref = analyze(traj, AnalysisOptions(**OPTS, chunk_windows=12))
    lazy = analyze(traj.chunk({"frame": frame_chunk}), AnalysisOptions(**OPTS, chunk_windows=chunk_windows))
    xr.testing.assert_allclose(lazy, ref, rtol=1e-10, atol=1e-14)


def test_the_task_memory_cap_shortens_chunks_at_large_n_only(traj, monkeypatch):
    from polyshear.analysis import pipeline

    assert pipeline.windows_per_task(50, 2500) == 50
    assert 1 <= pipeline.windows_per_task(50, 160_000) < 50
    assert pipeline.windows_per_task(50, 10**9) == 1
    assert pipeline.windows_per_task(50, 160_000) * 160_000 * pipeline.WINDOW_BYTES <= pipeline.TASK_BYTES
    ref = analyze(traj, AnalysisOptions(**OPTS))
    monkeypatch.setattr(pipeline, "TASK_BYTES", 2 * 300 * pipeline.WINDOW_BYTES)  # two windows per task here
    capped = analyze(traj, AnalysisOptions(**OPTS))
    xr.testing.assert_allclose(capped, ref, rtol=1e-10, atol=1e-14)


def test_results_are_schema_valid_and_survive_netcdf(traj, tmp_path):
    res = traj.polyshear.analyze(AnalysisOptions(**OPTS))
    schema.validate(res, "results")
    res.to_netcdf(tmp_path / "r.nc")
    back = xr.open_dataset(tmp_path / "r.nc")
    schema.validate(back, "results")
    assert back.attrs["trajectory_box_length"] == traj.attrs["box_length"]
    assert back.attrs["polyshear_version"] == polyshear.__version__
    # counts are kept where values are NaN; bin counts add up to the disks and samples
    assert int(res["disk_count"].sum()) == traj.sizes["particle"]
    assert int(res["msd_count"].sum()) == traj.sizes["particle"] * res.attrs["n_windows"]


def test_permuting_disks_changes_nothing(traj):
    perm = np.random.default_rng(0).permutation(traj.sizes["particle"])
    shuffled = traj.isel(particle=perm).assign_coords(particle=np.arange(perm.size))
    a = analyze(traj, AnalysisOptions(**OPTS))
    b = analyze(shuffled, AnalysisOptions(**OPTS))
    xr.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-14)


def test_rstar_versus_delta_collects_systems(traj):
    a = analyze(traj, AnalysisOptions(**OPTS))
    table = rstar_versus_delta([a, a])
    assert table.sizes["system"] == 2 and np.all(table["delta"] > 0.4)
    with pytest.raises(InputError):
        rstar_versus_delta([])


def test_unknown_option_is_refused(traj):
    with pytest.raises(InputError, match="windwo"):
        analyze(traj, windwo=0.01)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "polyshear", "analyze", *args], capture_output=True, text=True)


def test_cli_writes_results_and_refuses_bad_input(traj, tmp_path):
    path = tmp_path / "t.nc"
    traj.to_netcdf(path)
    out = tmp_path / "r.nc"
    common = ["--r-max", "10", "--xy-extent", "6", "--far-offset", "2", "--far-max", "10", "--no-progress"]
    ok = _cli(str(path), "--out", str(out), *common, "--reference-range", "2.0-2.8")
    assert ok.returncode == 0, ok.stderr
    schema.validate(xr.open_dataset(out), "results")
    for bad, match in [(["--window", "0.0075"], "multiple"), (["--reference-range", "7-8"], "holds no disks"),
                       (["--r-max", "400"], "half the box")]:
        target = tmp_path / "bad.nc"
        run = _cli(str(path), "--out", str(target), *common, *bad)
        assert run.returncode == 2 and match in run.stderr and len(run.stderr.strip().splitlines()) == 1
        assert not target.exists()
    not_traj = tmp_path / "x.nc"
    xr.Dataset({"a": ("q", [1.0])}).to_netcdf(not_traj)
    run = _cli(str(not_traj), "--out", str(tmp_path / "bad.nc"))
    assert run.returncode == 2 and "not a valid" in run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc", "t.nc", "x.nc"]


def test_a_distributed_client_gives_the_same_result(traj):
    from dask.distributed import Client, LocalCluster

    ref = analyze(traj, AnalysisOptions(**OPTS))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster:
        with Client(cluster):
            res = analyze(traj.chunk({"frame": 5}), AnalysisOptions(**OPTS, chunk_windows=2))
    xr.testing.assert_allclose(res, ref, rtol=1e-10, atol=1e-14)


def test_analyze_inside_a_one_thread_worker_task_does_not_wait_on_itself(traj):
    from dask.distributed import Client, LocalCluster

    ref = analyze(traj, AnalysisOptions(**OPTS))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            future = client.submit(lambda ds: analyze(ds, AnalysisOptions(**OPTS, chunk_windows=2)), traj.chunk({"frame": 5}))
            res = future.result(timeout=120)
    xr.testing.assert_allclose(res, ref, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("window, stride, expected", [(0.01, None, 6), (0.01, 1, 11), (0.015, 2, 5)])
def test_longer_and_overlapping_windows_are_counted(traj, window, stride, expected):
    res = analyze(traj, AnalysisOptions(**OPTS, window=window, stride=stride))
    assert res.attrs["n_windows"] == expected
    assert int(res["msd_count"].sum()) == expected * traj.sizes["particle"]
    assert int(res["block_windows"].sum()) == expected
