"""Pooling runs of one system (`polyshear.analysis.ensemble.pool`): invariances, copies,
a brute-force between-run error, refusals, and no between-run error below 3 runs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshear import stats, synthetic
from polyshear.analysis import AnalysisOptions, FieldGrid, accumulate, ensemble
from polyshear.errors import InputError

SEEDS = (11, 12, 13, 14, 15)
OPTIONS = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6),
                          reference_ranges=((2.0, 2.8),), radius_bins=(0.5, 0.8, 1.2, 1.8, 2.8),
                          far_offset=2.0, far_max=8.0, n_blocks=3, chunk_windows=2)


@pytest.fixture(scope="module")
def runs():
    """(acc, attrs) of five cheap independent synthetic runs of one system."""
    out = []
    for seed in SEEDS:
        ds = synthetic.synthetic_trajectory(n=150, n_frames=7, alpha=5.0, a2=-0.01, n_sources=3, noise=0.01,
                                            seed=seed)
        ds.attrs["seed"] = seed
        out.append((accumulate(ds, OPTIONS, num_workers=1), dict(ds.attrs)))
    return out


def relabel(run, seed):
    acc, attrs = run
    return acc, {**attrs, "seed": seed}


@st.composite
def run_orders(draw, min_runs=1):
    """A subset of the five runs (at least ``min_runs``) in some order."""
    k = draw(st.integers(min_runs, len(SEEDS)))
    return draw(st.permutations(range(len(SEEDS))))[:k]


@st.composite
def copies(draw):
    """(which run, how many copies)."""
    return draw(st.integers(0, len(SEEDS) - 1)), draw(st.integers(1, 5))


@st.composite
def mismatches(draw):
    """(physical parameter, a value that differs from the runs')."""
    name = draw(st.sampled_from(ensemble.PHYSICAL))
    other = {"distribution": "bidisperse", "dissipation": "mean-field", "contact_law": "harmonic",
             "preconditioner": "jacobi"}
    if name in other:
        return name, other[name]
    return name, draw(st.sampled_from([1.5, 2.0, 0.5])) * (1 if name != "n" else 2)


def between(res):
    return {name: res[name].values for name in res.data_vars if name.endswith("_error_between_runs")}


@settings(max_examples=6)
@given(order=run_orders(min_runs=2))
def test_pooling_does_not_depend_on_the_order_of_the_runs(runs, order):
    ordered = ensemble.pool([runs[i] for i in order], OPTIONS)
    canonical = ensemble.pool([runs[i] for i in sorted(order)], OPTIONS)
    for name in canonical.variables:
        np.testing.assert_array_equal(ordered[name].values, canonical[name].values, err_msg=name)


@settings(max_examples=5)
@given(pick=copies())
def test_copies_of_one_run_pool_to_that_run_with_no_scatter(runs, pick):
    j, k = pick
    single = ensemble.results(runs[j][0], OPTIONS, runs[j][1])
    pooled = ensemble.pool([relabel(runs[j], 100 + i) for i in range(k)], OPTIONS)
    for name in ("msd", "d2min", "a2", "size_a2", "a2_far", "radial_flow", "flow_x", "beta", "reference_a2_far",
                 "rstar", "rstar_fit_coefficients", "fraction_above_rstar_sampled"):
        np.testing.assert_allclose(pooled[name].values, single[name].values, rtol=1e-9, atol=1e-13, err_msg=name)
    # the pipeline's jackknife-error weights would move R* here: K copies have other block errors
    assert int(pooled["n_runs"]) == k
    for name, err in between(pooled).items():
        if k < 3:
            assert np.all(np.isnan(err)), name
            assert pooled[name].attrs["note"] == stats.FEWER_THAN_MIN
        else:
            scale = np.nanmax(np.abs(pooled[name.removesuffix("_error_between_runs")].values), initial=0.0)
            np.testing.assert_allclose(err[np.isfinite(err)], 0.0, atol=1e-10 * (1 + scale), err_msg=name)


@settings(max_examples=5)
@given(order=run_orders(min_runs=3))
def test_between_run_error_of_msd_matches_a_numpy_reference(runs, order):
    chosen = [runs[i] for i in order]
    res = ensemble.pool(chosen, OPTIONS)
    per_run = np.stack([acc["sums"]["msd"].sum(axis=0) for acc, _ in chosen])  # (K, bins, [count, Σ])
    k = len(chosen)
    rest = [per_run.sum(0) - per_run[i] for i in range(k)]
    loo = np.stack([r[:, 1] / r[:, 0] for r in rest])
    want = np.sqrt((k - 1) / k * ((loo - loo.mean(0)) ** 2).sum(0))
    np.testing.assert_allclose(res["msd_error_between_runs"].values, want, rtol=1e-9)
    np.testing.assert_array_equal(res["msd_error_within_run"].values, res["msd_error"].values)
    assert res.sizes["block"] == sum(acc["block_windows"].size for acc, _ in chosen)


@settings(max_examples=12)
@given(bad=mismatches(), where=st.integers(1, len(SEEDS) - 1))
def test_runs_of_another_system_are_refused_naming_the_parameter(runs, bad, where):
    name, value = bad
    chosen = list(runs)
    acc, attrs = chosen[where]
    chosen[where] = (acc, {**attrs, name: value})
    with pytest.raises(InputError, match=rf"differ in {name} "):
        ensemble.pool(chosen, OPTIONS)


def test_equal_seeds_other_bins_and_empty_input_are_refused(runs):
    with pytest.raises(InputError, match="seed 11"):
        ensemble.pool([runs[0], relabel(runs[1], 11)], OPTIONS)
    acc, attrs = runs[1]
    with pytest.raises(InputError, match="radius_bins"):
        ensemble.pool([runs[0], ({**acc, "edges": acc["edges"] * 1.01}, attrs)], OPTIONS)
    with pytest.raises(InputError, match="option window"):
        ensemble.pool([runs[0], ({**acc, "ends": acc["ends"] + 1}, attrs)], OPTIONS)
    with pytest.raises(InputError, match="option affine_y"):
        ensemble.pool([({**runs[0][0], "options": {"affine_y": "start"}}, runs[0][1]),
                       ({**acc, "options": {"affine_y": "mid"}}, attrs)], OPTIONS)
    with pytest.raises(InputError, match="at least one run"):
        ensemble.pool([], OPTIONS)


def test_two_runs_say_in_words_that_there_is_no_between_run_error(runs):
    res = ensemble.pool(runs[:2], OPTIONS)
    errs = between(res)
    assert {"msd_error_between_runs", "rstar_error_between_runs", "beta_error_between_runs",
            "fraction_above_rstar_sampled_error_between_runs", "flow_x_error_between_runs"} <= set(errs)
    assert all(np.all(np.isnan(v)) for v in errs.values())
    assert res.attrs["between_run_error"] == stats.FEWER_THAN_MIN
    five = ensemble.pool(runs, OPTIONS)
    assert np.isfinite(five["msd_error_between_runs"].values).all() and five.attrs["n_runs"] == 5
