"""Radius distributions, their analytic moments and polydispersity.

Lengths are in units of the mean radius <R>: every sample is rescaled so that its mean
is exactly 1, and the analytic moments are quoted in the same units.

- ``exponential``: P(R) ∝ exp(-R/λ) on [R_min, α R_min] with λ = R_min (the paper's).
- ``bidisperse``: equal numbers of two sizes in ratio 1 : 1.4.
"""

from __future__ import annotations

import math

import numpy as np

from polyshear.errors import InputError

DISTRIBUTIONS = ("exponential", "bidisperse")
BIDISPERSE_RATIO = 1.4


def _exponential_raw_moment(alpha: float, n: int) -> float:
    """∫_1^α x^n e^(-x) dx in units of R_min (incomplete gamma, closed form for integer n)."""

    def antiderivative(x: float) -> float:
        # -e^(-x) Σ_k n!/k! x^k
        return -math.exp(-x) * sum(math.factorial(n) / math.factorial(k) * x**k for k in range(n + 1))

    return antiderivative(alpha) - antiderivative(1.0)


def moments(distribution: str, alpha: float = 10.0) -> dict[str, float]:
    """Analytic moments in units of <R>: ``delta``, ``r_min``, ``r_max``, ``mean_r2``."""
    if distribution == "bidisperse":
        small = 2.0 / (1.0 + BIDISPERSE_RATIO)
        large = BIDISPERSE_RATIO * small
        mean_r2 = 0.5 * (small**2 + large**2)
        return dict(delta=math.sqrt(mean_r2 - 1.0), r_min=small, r_max=large, mean_r2=mean_r2)
    check_distribution(distribution, alpha)
    if alpha == 1.0:
        return dict(delta=0.0, r_min=1.0, r_max=1.0, mean_r2=1.0)
    z, m1, m2 = (_exponential_raw_moment(alpha, n) for n in (0, 1, 2))
    mean, mean_sq = m1 / z, m2 / z
    mean_r2 = mean_sq / mean**2
    return dict(delta=math.sqrt(max(mean_r2 - 1.0, 0.0)), r_min=1.0 / mean, r_max=alpha / mean, mean_r2=mean_r2)


def cdf(r: np.ndarray, distribution: str, alpha: float = 10.0) -> np.ndarray:
    """P(R <= r) for radii r in units of <R>."""
    r = np.asarray(r, dtype=float)
    m = moments(distribution, alpha)
    if distribution == "bidisperse":
        return 0.5 * (r >= m["r_min"]) + 0.5 * (r >= m["r_max"])
    if alpha == 1.0:
        return (r >= 1.0).astype(float)
    x = np.clip(r / m["r_min"], 1.0, alpha)  # back to units of R_min
    return (math.exp(-1.0) - np.exp(-x)) / (math.exp(-1.0) - math.exp(-alpha))


def sample(n: int, distribution: str, alpha: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` radii, rescaled so that their mean is exactly 1 (bidisperse: n//2 small, shuffled)."""
    check_distribution(distribution, alpha)
    if distribution == "bidisperse":
        r = np.where(np.arange(n) < n // 2, 1.0, BIDISPERSE_RATIO)
        rng.shuffle(r)
    else:
        u = rng.random(n)
        # inverse CDF of e^(-x) on [1, α], in units of R_min
        r = -np.log(math.exp(-1.0) - u * (math.exp(-1.0) - math.exp(-alpha)))
    return r / r.mean()


def polydispersity(radii: np.ndarray) -> float:
    """δ = std(R) / <R> of a sample."""
    radii = np.asarray(radii, dtype=float)
    return float(radii.std() / radii.mean())


def check_distribution(distribution: str, alpha: float) -> None:
    if distribution not in DISTRIBUTIONS:
        raise InputError(f"unknown distribution {distribution!r} (choose from {', '.join(DISTRIBUTIONS)})")
    if distribution == "exponential" and not (alpha >= 1.0 and math.isfinite(alpha)):
        raise InputError(f"alpha must be a finite number >= 1 (got {alpha})")
