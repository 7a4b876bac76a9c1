"""The jackknife formulas of `polyshear.stats` against brute-force references, and the
coverage of the between-run error on synthetic ensembles whose truth is known."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import stats
from polyshear.analysis import fits


@st.composite
def grouped_sums(draw, min_groups=1, max_groups=7, max_width=4):
    """Per-group [count, Σy] rows (groups, width, 2): positive counts, bounded sums."""
    k = draw(st.integers(min_groups, max_groups))
    width = draw(st.integers(1, max_width))
    counts = draw(st.lists(st.lists(st.integers(1, 50), min_size=width, max_size=width), min_size=k, max_size=k))
    means = draw(st.lists(st.lists(st.floats(-10, 10), min_size=width, max_size=width), min_size=k, max_size=k))
    c = np.array(counts, dtype=float)
    return np.stack([c, c * np.array(means)], axis=-1)


def ratio(total):
    with np.errstate(invalid="ignore", divide="ignore"):  # a leave-out with no samples is NaN
        return total[..., 1] / total[..., 0]


def brute_jackknife(groups):
    """Leave-one-out of the ratio Σy/Σc and (n−1)/n Σ(θ_k − θ̄)², written out in loops."""
    n, width = groups.shape[0], groups.shape[1]
    out = []
    for j in range(width):
        loo = []
        for k in range(n):
            c = sum(groups[i, j, 0] for i in range(n) if i != k)
            y = sum(groups[i, j, 1] for i in range(n) if i != k)
            loo.append(y / c)
        mean = sum(loo) / n
        out.append(math.sqrt((n - 1) / n * sum((v - mean) ** 2 for v in loo)))
    return np.array(out)


@given(groups=grouped_sums(min_groups=3))
def test_leave_one_run_out_error_matches_a_brute_force_reference(groups):
    value, err, note = stats.run_jackknife(ratio, groups)
    np.testing.assert_allclose(value, groups[..., 1].sum(0) / groups[..., 0].sum(0), rtol=1e-12)
    np.testing.assert_allclose(err, brute_jackknife(groups), rtol=1e-9, atol=1e-9)
    assert note == ""


@given(groups=grouped_sums(min_groups=2))
def test_block_jackknife_matches_the_same_reference(groups):
    _, err = stats.block_jackknife(ratio, groups.sum(0), groups)
    np.testing.assert_allclose(err, brute_jackknife(groups), rtol=1e-9, atol=1e-9)


@st.composite
def equal_blocks(draw):
    """B ≥ 2 blocks of equal counts (the mean of blocks = the pooled ratio)."""
    b = draw(st.integers(2, 20))
    means = np.array(draw(st.lists(st.floats(-5, 5), min_size=b, max_size=b)))
    count = draw(st.integers(1, 30))
    return np.stack([np.full(b, float(count)), count * means], axis=-1)


@given(blocks=equal_blocks())
def test_the_jackknife_of_a_mean_is_its_textbook_standard_error(blocks):
    # (B−1)/B: for equal blocks σ_J = s/√B exactly; with 1/B it would be s/√(B (B−1)),
    # with no factor √(B/(B−1)) times too big — both fail here
    means = blocks[:, 1] / blocks[:, 0]
    want = np.std(means, ddof=1) / np.sqrt(len(means))
    _, err = stats.block_jackknife(ratio, blocks.sum(0), blocks)
    assert float(err) == pytest.approx(want, rel=1e-9, abs=1e-12)


@given(groups=grouped_sums(min_groups=1, max_groups=2))
def test_fewer_than_three_runs_have_no_between_run_error(groups):
    _, err, note = stats.run_jackknife(ratio, groups)
    assert np.all(np.isnan(err)) and note == stats.FEWER_THAN_MIN


@given(groups=grouped_sums(min_groups=1, max_groups=1), k=st.integers(3, 8))
def test_copies_of_one_run_scatter_by_nothing(groups, k):
    value, err, _ = stats.run_jackknife(ratio, np.repeat(groups, k, axis=0))
    np.testing.assert_allclose(value, ratio(groups[0]), rtol=1e-12)
    np.testing.assert_allclose(err, 0.0, atol=1e-12 * (1 + np.abs(value).max()))


def test_a_leave_out_without_a_value_gives_nan_not_a_smaller_error():
    groups = np.array([[[1.0, 1.0]], [[1.0, 2.0]], [[0.0, 0.0]], [[1.0, 4.0]]])
    lone = np.array([[[0.0, 0.0]], [[0.0, 0.0]], [[1.0, 3.0]]])  # only run 2 has data
    assert np.isfinite(stats.run_jackknife(ratio, groups)[1]).all()
    assert np.isnan(stats.run_jackknife(ratio, lone)[1]).all()


# Calibration. Each trial is an ensemble of K runs; a run has n_k samples of a quantity
# with known mean, so the truth is known. The share of T trials whose ±1σ between-run
# interval covers the truth is compared with the Gaussian 68.3 %, in a band of ±3.5
# binomial spreads √(p(1−p)/T): 63.1–73.5 % at T = 1000 (the mean), 60.2–76.4 % at
# T = 400 (R*, whose fit costs more). For K runs the interval is a t interval with K − 1
# degrees of freedom: 67.0 % at K = 20, inside the band (at K = 5 it would be 62.6 %:
# few runs undercover). docs/statistics.md gives the measured shares.
K = 20


def band(trials, p=0.683, spreads=3.5):
    half = spreads * math.sqrt(p * (1 - p) / trials)
    return p - half, p + half


def coverage(estimate_and_error, truth, rng, trials):
    """Share of ``trials`` ensembles whose value ± error covers ``truth``."""
    hits = 0
    for _ in range(trials):
        value, err = estimate_and_error(rng)
        hits += abs(value - truth) <= err
    return hits / trials


def test_between_run_error_of_a_pooled_mean_covers_the_truth_68_percent_of_the_time():
    mu, sigma = 0.3, 1.0

    def trial(rng):
        n = rng.integers(20, 200, size=K).astype(float)  # runs of different lengths
        y = mu * n + sigma * np.sqrt(n) * rng.standard_normal(K)
        value, err, _ = stats.run_jackknife(ratio, np.stack([n, y], axis=-1))
        return float(value), float(err)

    share = coverage(trial, mu, np.random.default_rng(2026), 1000)
    assert band(1000)[0] <= share <= band(1000)[1], share


def test_between_run_error_of_rstar_covers_the_truth_68_percent_of_the_time():
    # far field a2(R) = −0.02 (R − 1.7) + 0.003 (R − 1.7)² per radius bin, as a run's sums
    radius = np.geomspace(0.55, 4.5, 10)
    counts = np.round(2500 * np.exp(-radius) / np.exp(-radius).sum()) + 2
    true_a2 = -0.02 * (radius - 1.7) + 0.003 * (radius - 1.7) ** 2
    truth = fits.rstar_count_weighted(radius, true_a2, counts)[0]
    assert truth == pytest.approx(1.7, abs=1e-9)

    def rstar(total):
        return fits.rstar_count_weighted(radius, total[:, 1] / total[:, 0], total[:, 0])[0]

    def trial(rng):
        y = counts * true_a2 + 0.05 * np.sqrt(counts) * rng.standard_normal((K, radius.size))
        runs = np.stack([np.broadcast_to(counts, y.shape), y], axis=-1)
        value, err, _ = stats.run_jackknife(rstar, runs)
        return float(value), float(err)

    share = coverage(trial, truth, np.random.default_rng(7), 400)
    assert band(400)[0] <= share <= band(400)[1], share
