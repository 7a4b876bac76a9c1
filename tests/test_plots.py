"""The results plots (`polyshear.plots`, ``res.polyshear.plot_*``): what they draw from small
synthetic results, which error bars they choose, and what they refuse."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from polyshear import plots, synthetic  # noqa: E402
from polyshear.analysis import AnalysisOptions, FieldGrid, analyze  # noqa: E402
from polyshear.errors import InputError  # noqa: E402

OPTIONS = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=10),
                          reference_ranges=((2.0, 2.8), (0.5, 1.0)), radius_bins=(0.5, 0.8, 1.2, 1.8, 2.8, 4.0),
                          far_offset=2.0, far_max=8.0, n_blocks=3, chunk_windows=2)


def trajectory(seed):
    ds = synthetic.synthetic_trajectory(n=150, n_frames=7, alpha=5.0, a2=-0.01, n_sources=3, noise=0.01, seed=seed)
    ds.attrs["seed"] = seed
    return ds


@pytest.fixture(scope="module")
def one_run():
    return trajectory(21)


@pytest.fixture(scope="module")
def res(one_run):
    return analyze(one_run, OPTIONS, num_workers=1)


@pytest.fixture(scope="module")
def pooled():
    return analyze([trajectory(s) for s in (21, 22, 23)], OPTIONS, num_workers=1)


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def drawn(ax):
    """(x, y, yerr) of the one error-bar curve on ``ax``."""
    (container,) = ax.containers
    x, y = container.lines[0].get_data()
    (bars,) = container.lines[2]
    segments = bars.get_segments()
    return np.asarray(x), np.asarray(y), np.array([0.5 * (s[1][1] - s[0][1]) for s in segments])


def test_plot_msd_draws_every_finite_bin_with_its_within_run_error(res):
    ax = res.polyshear.plot_msd()
    x, y, err = drawn(ax)
    ok = np.isfinite(res.msd.values)
    assert ok.sum() >= 3 and x.size == ok.sum()
    np.testing.assert_allclose(x, res.radius_mean.values[ok])
    np.testing.assert_allclose(y, res.msd.values[ok])
    np.testing.assert_allclose(err, res.msd_error.values[ok], rtol=1e-6)
    assert "within-run" in ax.get_legend_handles_labels()[1][0] and "1 run" in ax.get_legend_handles_labels()[1][0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert ax.get_ylabel() == res.msd.attrs["long_name"]


def test_pooled_results_get_between_run_error_bars(pooled):
    assert np.isfinite(pooled.msd_error_between_runs.values).any()
    ax = plots.plot_msd(pooled)
    x, y, err = drawn(ax)
    ok = np.isfinite(pooled.msd.values)
    assert x.size == ok.sum()
    np.testing.assert_allclose(err, np.nan_to_num(pooled.msd_error_between_runs.values[ok]), rtol=1e-6)
    assert ax.get_legend_handles_labels()[1][0] == "3 runs, between-run errors"


def test_between_run_errors_all_nan_fall_back_to_within_run(res):
    nan = res.assign(msd_error_between_runs=("radius_bin", np.full(res.sizes["radius_bin"], np.nan)))
    assert plots.error_bars(nan, "msd")[1] == "within-run"
    fake = res.assign(msd_error_between_runs=("radius_bin", np.arange(res.sizes["radius_bin"], dtype=float)))
    errors, kind = plots.error_bars(fake, "msd")
    assert kind == "between-run" and errors.tolist() == list(range(res.sizes["radius_bin"]))


def test_plot_a2_draws_far_field_points_and_the_zero_line_once(res):
    ax = res.polyshear.plot_a2()
    res.polyshear.plot_a2(ax=ax, fit=False)
    ok = np.isfinite(res.a2_far.values)
    assert ok.sum() >= 2
    for container in ax.containers:
        x, y = container.lines[0].get_data()
        np.testing.assert_allclose(y, res.a2_far.values[ok])
        assert len(container.lines[2][0].get_segments()) == ok.sum()
    assert sum(line.get_gid() == "polyshear-zero" for line in ax.lines) == 1
    fits = [line for line in ax.lines if len(line.get_xdata()) == 100]
    assert len(fits) == (1 if np.all(np.isfinite(res.rstar_fit_coefficients.values)) else 0)


def test_plot_flow_arrows_one_per_occupied_bin_and_merged_when_asked(res):
    k = plots.reference_index(res, "2-2.8")
    ax = res.polyshear.plot_flow("2-2.8", max_arrows=None)
    (quiver,) = [c for c in ax.collections if isinstance(c, matplotlib.quiver.Quiver)]
    assert quiver.N == int((res.flow_count.values[k] > 0).sum()) > 0
    merged = res.polyshear.plot_flow((2.0, 2.8), max_arrows=5, colorbar=False)
    (quiver,) = [c for c in merged.collections if isinstance(c, matplotlib.quiver.Quiver)]
    count = res.flow_count.values[k].reshape(5, 2, 5, 2).sum(axis=(1, 3))
    assert quiver.N == int((count > 0).sum())
    assert [p.get_radius() for p in ax.patches] == [pytest.approx(float(res.reference_radius_mean[k]))]


def test_plot_flow_radial_one_cell_per_bin_within_shown_r(res):
    ax = res.polyshear.plot_flow(0.5, kind="radial", shown_r=4.0)
    (mesh,) = [c for c in ax.collections if isinstance(c, matplotlib.collections.QuadMesh)]
    shown = int(np.sum(res.r_upper.values <= 4.0 + 1e-9))
    assert mesh.get_array().size == shown * res.sizes["theta"]
    assert ax.get_xlim() == pytest.approx((-4.0, 4.0))


def test_a_trajectory_and_unknown_choices_are_refused_in_one_line(one_run, res):
    for call in (lambda: one_run.polyshear.plot_msd(), lambda: one_run.polyshear.plot_flow(),
                 lambda: one_run.polyshear.plot_a2()):
        with pytest.raises(InputError, match="results Dataset.*got a trajectory") as err:
            call()
        assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="no reference range '3-4'.*2-2.8, 0.5-1"):
        res.polyshear.plot_flow("3-4")
    with pytest.raises(InputError, match="kind must be"):
        res.polyshear.plot_flow(kind="stream")
    with pytest.raises(InputError, match="no d3min"):
        res.polyshear.plot_msd(var="d3min")


def test_trajectory_methods_refuse_a_results_dataset_in_one_line(res, tmp_path):
    for call in (lambda: res.polyshear.nonaffine(), lambda: res.polyshear.analyze(),
                 lambda: res.polyshear.d2min(), lambda: res.polyshear.to_gsd(tmp_path / "x.gsd")):
        with pytest.raises(InputError, match="needs a trajectory, got a results Dataset"):
            call()
    assert not list(tmp_path.iterdir())


def test_plots_is_reachable_from_the_package_without_loading_matplotlib_on_import():
    import subprocess
    import sys

    code = ("import sys, polyshear; import polyshear.analysis; assert 'matplotlib' not in sys.modules; "
            "assert callable(polyshear.plots.plot_msd); assert 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
