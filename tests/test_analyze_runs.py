"""Several runs of one system through `analyze([ds, ...])` and ``python -m polyshear analyze A B C``:
pooled with shared radius edges, mismatches refused naming the parameter (ValueError /
exit status 2), no between-run error with fewer than 3 runs (said in words)."""

import numpy as np
import pytest
import xarray as xr

from polyshear import schema
from polyshear.analysis import AnalysisOptions, FieldGrid, accumulate, analyze, ensemble
from polyshear.analysis.pipeline import shared_radius_edges
from polyshear.cli import main
from polyshear.synthetic import synthetic_trajectory

OPTIONS = AnalysisOptions(grid=FieldGrid(r_max=10.0, n_r=5, n_theta=8, xy_extent=6.0, n_xy=4), radius_bins=4,
                          reference_ranges=((2.0, 2.8),), far_offset=2.0, far_max=10.0, n_blocks=2)
G = ["--r-max", "10", "--n-r", "5", "--n-theta", "8", "--xy-extent", "6", "--n-xy", "4", "--far-offset", "2",
     "--far-max", "10", "--radius-bins", "4", "--reference-range", "2.0-2.8", "--blocks", "2", "--no-progress"]


def run(seed, **changes):
    ds = synthetic_trajectory(**{**dict(n=300, n_frames=5, a2=-0.01, n_sources=4, noise=0.01, first_strain=0.95,
                                        seed=seed), **changes})
    ds.attrs["seed"] = seed
    return ds


@pytest.fixture(scope="module")
def runs():
    return [run(s) for s in (3, 1, 2)]


@pytest.fixture(scope="module")
def files(runs, tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    paths = []
    for ds in runs:
        paths.append(folder / f"s{ds.attrs['seed']}.nc")
        ds.to_netcdf(paths[-1])
    return paths


def test_a_list_is_the_pool_of_each_run_accumulated_on_shared_edges(runs):
    res = analyze(runs, OPTIONS, num_workers=1)
    edges = shared_radius_edges("exponential", 10.0, 4)
    shared = AnalysisOptions(**{**OPTIONS.__dict__, "radius_bins": tuple(edges)})
    ref = ensemble.pool([(accumulate(ds, shared, num_workers=1), dict(ds.attrs)) for ds in runs], shared)
    xr.testing.assert_identical(res.drop_attrs(), ref.drop_attrs())
    np.testing.assert_allclose(np.r_[res["radius_bin_lower"].values, res["radius_bin_upper"].values[-1]], edges)
    assert int(res["n_runs"]) == 3 and list(res["run_seeds"].values) == [1, 2, 3]
    assert np.isfinite(float(res["msd_error_between_runs"].values[1]))
    schema.validate(res, "results")


def test_runs_of_another_system_or_the_same_seed_are_refused_before_any_work(runs):
    with pytest.raises(ValueError, match="differ in alpha"):
        analyze([runs[0], run(7, alpha=5.0)], OPTIONS, num_workers=1)
    with pytest.raises(ValueError, match="seed 3"):
        analyze([runs[0], runs[0]], OPTIONS, num_workers=1)


def test_two_runs_say_there_is_no_between_run_error(runs):
    res = analyze(runs[:2], OPTIONS, num_workers=1)
    assert np.isnan(float(res["rstar_error_between_runs"])) and np.all(np.isnan(res["msd_error_between_runs"]))
    assert "fewer than 3 runs" in res.attrs["between_run_error"]
    assert "fewer than 3 runs" in res["msd_error_between_runs"].attrs["note"]


def cli(argv, capsys):
    try:
        code = main(["analyze", *map(str, argv)])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def test_command_line_pools_three_files(files, runs, tmp_path, capsys):
    out = tmp_path / "pooled.nc"
    code, err = cli([*files, "--out", out, *G], capsys)
    assert code == 0, err
    assert "3 runs pooled" in err
    with xr.open_dataset(out) as got:
        assert int(got["n_runs"]) == 3
        ref = analyze(runs, OPTIONS, num_workers=1)
        np.testing.assert_array_equal(got["msd_error_between_runs"].values, ref["msd_error_between_runs"].values)


def test_command_line_refuses_a_mismatch_in_one_line_with_status_2(files, tmp_path, capsys):
    other = tmp_path / "other.nc"
    run(9, phi=0.9).to_netcdf(other)
    out = tmp_path / "never.nc"
    code, err = cli([files[0], other, "--out", out, *G], capsys)
    assert code == 2
    assert err.strip().count("\n") == 0 and "phi" in err
    assert not out.exists() and list(tmp_path.iterdir()) == [other]
