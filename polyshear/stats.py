"""Error estimates: the block jackknife within a run, the leave-one-run-out jackknife between runs.

Both are the delete-one jackknife (Efron & Stein 1981; Efron & Tibshirani 1993, ch. 11):
for n groups (strain blocks of one run, or whole runs of one system) and a statistic θ of
summed data, θ_(k) is θ of the total with group k left out and

    σ² = (n − 1)/n · Σ_k (θ_(k) − θ̄_(·))²,   θ̄_(·) = mean of the θ_(k).

For the mean of n equal-weight groups this is exactly s²/n (s² the sample variance of the
group means, ddof 1), the textbook standard error. The statistic itself is always
evaluated on the total (all groups), never averaged over the θ_(k).

Shapes: ``total`` is any array, ``groups`` stacks one such array per group on axis 0 and
sums to ``total``; the statistic maps a total to a scalar or an array of any shape.
Leave-outs where θ is not finite make the error NaN at that element (no silent drop).
See docs/statistics.md for why a jackknife, not a bootstrap, over runs.
"""

from __future__ import annotations

import numpy as np

MIN_RUNS = 3
FEWER_THAN_MIN = "fewer than 3 runs: no between-run error"


def jackknife_error(leave_outs) -> np.ndarray:
    """√((n−1)/n Σ (θ_(k) − θ̄)²) over axis 0 of the leave-one-out values; NaN where any is
    not finite, and everywhere for n < 2.

    Parameters
    ----------
    leave_outs : numpy.ndarray
        θ_(k), the estimate with group k left out, on axis 0.

    Returns
    -------
    numpy.ndarray
        The jackknife standard error (the shape of one θ).
    """
    loo = np.asarray(leave_outs, dtype=float)
    n = loo.shape[0]
    if n < 2:
        return np.full(loo.shape[1:], np.nan)
    finite = np.all(np.isfinite(loo), axis=0)
    filled = np.where(finite, loo, 0.0)
    err = np.sqrt((n - 1) / n * ((filled - filled.mean(axis=0)) ** 2).sum(axis=0))
    return np.where(finite, err, np.nan)


def leave_one_out(stat, total, groups) -> np.ndarray:
    """θ(total − group_k) for every group k, stacked on axis 0.

    Parameters
    ----------
    stat : callable
        θ of a sum.
    total : numpy.ndarray
        The sum over all groups.
    groups : numpy.ndarray
        Per-group sums (K, ...).

    Returns
    -------
    numpy.ndarray
        θ(total − group_k) for k = 0 … K−1 on axis 0.
    """
    total = np.asarray(total)
    return np.stack([np.asarray(stat(total - groups[k]), dtype=float) for k in range(len(groups))])


def block_jackknife(stat, total, blocks) -> tuple[np.ndarray, np.ndarray]:
    """(θ(total), within-run standard error) from the per-block sums ``blocks`` (B, ...).

    The blocks are contiguous stretches of strain, so the error keeps the correlation
    between windows shorter than a block. NaN error for fewer than 2 blocks.

    Parameters
    ----------
    stat : callable
        θ of a sum of blocks (the sums' layout in, the estimate out).
    total : numpy.ndarray
        The sum over all blocks.
    blocks : numpy.ndarray
        Per-block sums (B, ...).

    Returns
    -------
    value : numpy.ndarray
        θ(total).
    error : numpy.ndarray
        Its block-jackknife standard error.
    """
    value = stat(total)
    if len(blocks) < 2:
        return value, np.full_like(np.asarray(value, dtype=float), np.nan)
    return value, jackknife_error(leave_one_out(stat, total, blocks))


def between_runs(leave_outs, n_runs: int | None = None) -> tuple[np.ndarray, str]:
    """(between-run standard error, note) from the leave-one-run-out values (K, ...).

    With fewer than `MIN_RUNS` runs the scatter of two runs says little about the spread of
    the ensemble, so the error is NaN and the note says so; the note is "" otherwise.

    Parameters
    ----------
    leave_outs : numpy.ndarray
        θ with each run left out (K, ...).
    n_runs : int, optional
        K (default: the length of ``leave_outs``).

    Returns
    -------
    error : numpy.ndarray
        The between-run standard error (...), NaN below `MIN_RUNS` runs.
    note : str
        Why it is NaN, else "".
    """
    loo = np.asarray(leave_outs, dtype=float)
    k = loo.shape[0] if n_runs is None else int(n_runs)
    if k < MIN_RUNS:
        return np.full(loo.shape[1:], np.nan), FEWER_THAN_MIN
    return jackknife_error(loo), ""


def run_jackknife(stat, runs) -> tuple[np.ndarray, np.ndarray, str]:
    """(θ of all runs pooled, between-run error, note) for per-run sums ``runs`` (K, ...).

    Parameters
    ----------
    stat : callable
        θ of a sum.
    runs : numpy.ndarray
        Per-run sums (K, ...).

    Returns
    -------
    value : numpy.ndarray
        θ of all runs pooled.
    error : numpy.ndarray
        The between-run standard error.
    note : str
        Why the error is NaN, else "".
    """
    runs = np.asarray(runs)
    total = runs.sum(axis=0)
    err, note = between_runs(leave_one_out(stat, total, runs) if len(runs) else np.empty((0,)), len(runs))
    return np.asarray(stat(total), dtype=float), err, note


__all__ = ["FEWER_THAN_MIN", "MIN_RUNS", "between_runs", "block_jackknife", "jackknife_error", "leave_one_out",
           "run_jackknife"]
