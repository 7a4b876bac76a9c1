"""Fits on binned results: A₂ cos 2θ per r, far-field averages, power laws, R*, R* versus δ.

Sign convention (DESIGN §1): the paper's angle is θ_p = θ − π/4 with θ the usual angle
from the flow direction x̂, so A₂ cos 2θ_p = A₂ sin 2θ. A₂ < 0 means outward motion
along the compressive directions (upper-left / lower-right for u = γ̇ y x̂) and inward
along the extensional ones (upper-right / lower-left).

All functions take plain arrays and return plain arrays; empty or underdetermined
inputs give NaN (never an error), with the number of points used returned alongside.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from polyshear import sizes
from polyshear.analysis import lstsq
from polyshear.errors import InputError


def bin_means(sums: np.ndarray) -> np.ndarray:
    """Per-bin means of channels 1.. of ``sums`` (..., K) whose channel 0 is the count; NaN where empty."""
    count = sums[..., :1]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, sums[..., 1:] / np.where(count > 0, count, 1), np.nan)


def fit_a2(polar: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A₂ per (…, r) from polar sums (…, n_r, n_theta, 3) = [count, Σ v·r̂, Σ sin 2θ].

    The field of each non-empty θ bin, m_k = Σ v·r̂ / count, is fitted by least squares
    (bins weighted equally, as for a fit to the field map) to A₂ x_k, where
    x_k = ⟨sin 2θ⟩ over the bin's pairs (= cos 2θ_p; exact for any bin width).
    Returns (A₂, standard error from the residuals, number of θ bins used).

    Parameters
    ----------
    polar : numpy.ndarray
        Polar sums (…, n_r, n_theta, 3).

    Returns
    -------
    a2 : numpy.ndarray
        A₂ (…, n_r), NaN where fewer than 2 θ bins hold pairs.
    error : numpy.ndarray
        Least-squares standard error (…, n_r).
    used : numpy.ndarray
        θ bins used (…, n_r).
    """
    means = bin_means(polar)
    m, x = means[..., 0], means[..., 1]
    ok = np.isfinite(m)
    m0, x0 = np.where(ok, m, 0.0), np.where(ok, x, 0.0)
    k = ok.sum(axis=-1)
    sxx = (x0 * x0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        a2 = np.where(sxx > 0, (m0 * x0).sum(axis=-1) / np.where(sxx > 0, sxx, 1), np.nan)
        resid = np.where(ok, m0 - a2[..., None] * x0, 0.0)
        var = (resid**2).sum(axis=-1) / np.where(k > 1, k - 1, 1)
        se = np.where((k > 1) & (sxx > 0), np.sqrt(var / np.where(sxx > 0, sxx, 1)), np.nan)
    return a2, se, k


def far_field(a2: np.ndarray, r_centres: np.ndarray, reference_radius: np.ndarray,
              offset: float = 6.0, r_far: float = 40.0) -> tuple[np.ndarray, np.ndarray]:
    """⟨A₂⟩_r over R_i + offset <= r <= r_far (bin centres), per class (…, n_r) → (mean, bins used).

    Parameters
    ----------
    a2 : numpy.ndarray
        A₂ profiles (…, n_r).
    r_centres : numpy.ndarray
        The r bin centres (n_r,).
    reference_radius : numpy.ndarray
        Mean reference radius R_i of each profile (…).
    offset : float
        The far field starts at R_i + offset.
    r_far : float
        The far field ends at r_far.

    Returns
    -------
    mean : numpy.ndarray
        ⟨A₂⟩ over the far-field bins (…), NaN where none is finite.
    bins : numpy.ndarray
        Number of r bins averaged (…).
    """
    rr = np.asarray(reference_radius, dtype=float)[..., None]
    inside = (r_centres >= rr + offset) & (r_centres <= r_far) & np.isfinite(a2)
    n = inside.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, np.where(inside, a2, 0.0).sum(axis=-1) / np.where(n > 0, n, 1), np.nan)
    return mean, n


def power_law(radius, value, error=None, *, weights=None) -> tuple[float, float, float]:
    """Fit value = a R^β on log–log axes: (β, σ_β, a).

    Weights on the log axes: 1/relative error if ``error`` is given, ``weights`` if those
    are (at most one of the two), else 1. Points that are not finite and positive (value,
    error or weight) are ignored; fewer than 2 give NaN. With 3 or more, σ_β is scaled by
    the scatter about the line; with 2 (a bidisperse system) it is the propagated error
    of the two points, and NaN without errors.

    Parameters
    ----------
    radius : array_like
        R of each point.
    value : array_like
        The values (e.g. ⟨Δr²_NA⟩ per radius bin).
    error : array_like, optional
        Their standard errors.
    weights : array_like, optional
        Weights on the log axes instead of errors.

    Returns
    -------
    beta : float
        The exponent β.
    beta_error : float
        Its standard error.
    prefactor : float
        a.
    """
    radius, value = np.asarray(radius, float), np.asarray(value, float)
    if error is not None and weights is not None:
        raise InputError("power_law takes an error or weights, not both")
    ok = np.isfinite(radius) & np.isfinite(value) & (radius > 0) & (value > 0)
    if error is not None:
        err = np.asarray(error, float)
        ok &= np.isfinite(err) & (err > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            weights = value / err
    elif weights is not None:
        weights = np.asarray(weights, float)
        ok &= np.isfinite(weights) & (weights > 0)
    if ok.sum() < 2:
        return np.nan, np.nan, np.nan
    # without LAPACK, so that β has the same bits on every machine (polyshear.analysis.lstsq)
    x, y = lstsq.log(radius[ok]), lstsq.log(value[ok])
    w = weights[ok] if weights is not None else np.ones(x.size)
    a = np.column_stack([x, np.ones_like(x)]) * w[:, None]
    coef, r = lstsq.solve(a, y * w)
    if not np.isfinite(coef).all():
        return np.nan, np.nan, np.nan
    var = lstsq.normal_inverse(r)[0, 0]
    if ok.sum() == 2:  # a line through two points: no scatter to scale by
        sigma = math.sqrt(var) if error is not None else np.nan
        return float(coef[0]), float(sigma), math.exp(coef[1])
    resid = (y - (coef[0] * x + coef[1])) * w
    var *= float(np.sum(resid * resid)) / (x.size - 2)
    return float(coef[0]), math.sqrt(var), math.exp(coef[1])


def power_law_count_weighted(radius, value, disk_count) -> tuple[float, float, float]:
    """β with weights √(disks in the bin) on the log axes: a bin's relative error goes as
    1/√disks when every disk of a size scatters alike, and the weights do not move with
    the blocking (as 1/jackknife errors do). (β, σ_β from the scatter, a)."""
    count = np.asarray(disk_count, float)
    return power_law(radius, value, weights=np.sqrt(np.where(count > 0, count, np.nan)))


def zero_crossing(radius, value, error=None, degree: int = 2, *, weights=None) -> tuple[float, np.ndarray, str]:
    """R* where a polynomial fit (degree ≤ points − 1) of value(R) crosses zero inside the data.

    The fit minimises Σ w_k² (value_k − p(R_k))² with w = 1/error, or w = ``weights``
    (give at most one; neither: w = 1). Bins whose error or weight is not finite and
    positive are left out. Returns (R*, coefficients highest power first, reason). With
    several crossings in range, the one where the fit falls from positive to negative
    (small disks weak, large strong) nearest the data's own sign change is taken. R* is
    NaN and ``reason`` says why when there is none; ``reason`` is "" otherwise.

    Parameters
    ----------
    radius : array_like
        R of each point (radius bins' mean radius).
    value : array_like
        ⟨A₂,far⟩ per bin.
    error : array_like, optional
        Standard errors (weights 1/error).
    degree : int
        Polynomial degree (at most points − 1 is used).
    weights : array_like, optional
        Weights instead of errors.

    Returns
    -------
    rstar : float
        R*, NaN if the fit does not cross zero inside the data.
    coefficients : numpy.ndarray
        The fit, highest power first.
    reason : str
        Why R* is NaN, else "".
    """
    radius, value = np.asarray(radius, float), np.asarray(value, float)
    if error is not None and weights is not None:
        raise InputError("zero_crossing takes an error or weights, not both")
    if error is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            weights = 1.0 / np.asarray(error, float)
    ok = np.isfinite(radius) & np.isfinite(value)
    if weights is not None:
        weights = np.asarray(weights, float)
        ok &= np.isfinite(weights) & (weights > 0)
    n = int(ok.sum())
    if n < 2:
        return np.nan, np.full(degree + 1, np.nan), f"only {n} radius bins with a far-field value"
    deg = min(degree, n - 1)
    w = weights[ok] if weights is not None else None
    coef = lstsq.polyfit(radius[ok], value[ok], deg, w=w)  # the same bits on every machine
    coef = np.concatenate([np.zeros(degree - deg), coef])
    lo, hi = radius[ok].min(), radius[ok].max()
    if not np.isfinite(coef).all():
        return np.nan, coef, "the fit is degenerate (radius bins at too few distinct radii)"
    roots = lstsq.real_roots(np.trim_zeros(coef, "f")) if np.any(coef[:-1] != 0) else np.array([])
    roots = roots[(roots >= lo) & (roots <= hi)]
    if roots.size == 0:
        sign = "positive" if np.polyval(coef, 0.5 * (lo + hi)) > 0 else "negative"
        return np.nan, coef, f"fit stays {sign} over the data range {lo:.3g}-{hi:.3g}"
    slope = np.polyval(np.polyder(coef), roots)
    falling = roots[slope < 0]
    pick = falling if falling.size else roots
    order = np.argsort(radius[ok])
    v = value[ok][order]
    change = np.nonzero(np.diff(np.sign(v)) != 0)[0]
    target = radius[ok][order][change[0]] if change.size else 0.5 * (lo + hi)
    return float(pick[np.argmin(np.abs(pick - target))]), coef, ""


def rstar_error_weighted(radius, a2_far, a2_far_error, degree: int = 2) -> tuple[float, np.ndarray, str]:
    """R* as polyshear ≤ 0.3 estimated it, kept for comparison: the fit of ⟨A₂,far⟩(R)
    weighted by 1/(its block-jackknife error), unweighted when fewer than 2 bins have one.

    The weights are themselves noisy estimates that change with the blocking, so R* does
    too (docs/statistics.md): use `rstar_count_weighted`.
    """
    err = np.asarray(a2_far_error, float)
    err = np.where(np.isfinite(err) & (err > 0), err, np.nan)
    return zero_crossing(radius, a2_far, err if np.isfinite(err).sum() >= 2 else None, degree)


def rstar_count_weighted(radius, a2_far, disk_count, degree: int = 2) -> tuple[float, np.ndarray, str]:
    """R*: zero crossing of the fit of ⟨A₂,far⟩(R) with weights √(disks in the bin).

    A bin's far-field mean averages its reference disks, so its variance goes as
    1/(disks); weighting by counts is then the binned form of the unbinned least-squares
    fit of every reference disk's own far field against its radius (each disk weighs
    alike), and it does not change with the number of strain blocks. The binned form
    places each disk at its bin's mean radius; docs/statistics.md measures what is left
    of the dependence on the binning.
    """
    count = np.asarray(disk_count, float)
    return zero_crossing(radius, a2_far, degree=degree, weights=np.sqrt(np.where(count > 0, count, np.nan)))


def fraction_above(radius: np.ndarray, rstar: float, distribution: str, alpha: float) -> tuple[float, float]:
    """(sampled fraction of disks with R > R*, the distribution's P(R > R*)); NaN for NaN R*.

    Parameters
    ----------
    radius : numpy.ndarray
        The disks' radii (⟨R⟩).
    rstar : float
        R*.
    distribution : str
        The radius distribution (`polyshear.sizes`).
    alpha : float
        Its size ratio.

    Returns
    -------
    sampled : float
        Fraction of ``radius`` above R*.
    analytic : float
        P(R > R*) of the distribution.
    """
    if not np.isfinite(rstar):
        return np.nan, np.nan
    return float(np.mean(np.asarray(radius) > rstar)), float(1.0 - sizes.cdf(rstar, distribution, alpha))


def rstar_versus_delta(results) -> xr.Dataset:
    """R* (with error and reason), δ (sampled and analytic) and fractions above R*, per system.

    ``results``: several analyze result Datasets (see `polyshear.analysis.run.analyze`).
    Returns a Dataset along a ``system`` dimension, sorted by analytic δ.

    Parameters
    ----------
    results : iterable of xarray.Dataset
        Results of several systems.

    Returns
    -------
    xarray.Dataset
        ``rstar``, ``rstar_error``, ``delta_*`` and ``fraction_above_rstar_*`` along ``system``.
    """
    results = list(results)
    if not results:
        raise InputError("rstar_versus_delta needs at least one result Dataset")
    rows = []
    for res in results:
        if "rstar" not in res:
            raise InputError("rstar_versus_delta takes analyze result Datasets (no 'rstar' variable)")
        a = res.attrs
        rows.append(dict(
            label=f"{a['trajectory_distribution']}" + (f" alpha={a['trajectory_alpha']:g}" if a["trajectory_distribution"] == "exponential" else ""),
            distribution=a["trajectory_distribution"], alpha=float(a["trajectory_alpha"]),
            delta=float(res["delta_analytic"]), delta_sampled=float(res["delta_sampled"]),
            rstar=float(res["rstar"]), rstar_error=float(res["rstar_error"]),
            reason=str(res["rstar"].attrs.get("reason", "")),
            fraction_sampled=float(res["fraction_above_rstar_sampled"]),
            fraction_distribution=float(res["fraction_above_rstar_distribution"])))
    rows.sort(key=lambda r: r["delta"])
    col = {k: [r[k] for r in rows] for k in rows[0]}
    one = {"units": "1"}
    return xr.Dataset(
        {"rstar": ("system", col["rstar"], {**one, "long_name": "zero crossing R* of the far-field <A2>(R), in units of <R>"}),
         "rstar_error": ("system", col["rstar_error"], {**one, "long_name": "block-jackknife standard error of R*"}),
         "rstar_reason": ("system", col["reason"], {"long_name": "why R* is NaN (empty when it is not)"}),
         "delta": ("system", col["delta"], {**one, "long_name": "polydispersity std(R)/<R> of the distribution"}),
         "delta_sampled": ("system", col["delta_sampled"], {**one, "long_name": "polydispersity of the simulated disks"}),
         "fraction_above_rstar_sampled": ("system", col["fraction_sampled"], {**one, "long_name": "fraction of disks with R > R*"}),
         "fraction_above_rstar_distribution": ("system", col["fraction_distribution"], {**one, "long_name": "P(R > R*) of the distribution"})},
        coords={"system": ("system", col["label"]), "distribution": ("system", col["distribution"]),
                "alpha": ("system", col["alpha"])})
