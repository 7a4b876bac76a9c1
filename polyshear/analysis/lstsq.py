"""Small least-squares fits whose bits are the same on every machine.

NumPy's ``lstsq``, ``inv`` and ``polyfit`` call LAPACK and BLAS, whose kernels are chosen
for the CPU at run time and sum in different orders: the same β and R* fits came out with
other last bits under OpenBLAS's Haswell/Zen kernels than under its Sandybridge/Prescott
ones, on one machine (docs/performance.md, "Bit identity"). These fits have two or three
unknowns and tens of points, so they are done here by modified Gram–Schmidt with NumPy's
elementwise operations and pairwise sums, and logarithms through the C library; none of
those depends on the CPU's vector extensions.
"""

from __future__ import annotations

import math

import numpy as np


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """aᵀb by NumPy's pairwise sum (``np.dot`` would call BLAS)."""
    return float(np.sum(a * b))


def log(values) -> np.ndarray:
    """Natural logarithm of each value, by the C library's ``log``."""
    return np.array([math.log(v) for v in np.asarray(values, float).ravel()]).reshape(np.shape(values))


def solve(a, y) -> tuple[np.ndarray, np.ndarray]:
    """Least squares a c ≈ y for a (n, k) of full column rank: (c, R) with a = Q R.

    Modified Gram–Schmidt on the columns, then R c = Qᵀ y by back substitution. A column
    that depends on the earlier ones (|R_jj| below 1e-12 of its own norm) gives NaN.
    """
    q = np.array(a, dtype=float, copy=True)
    rhs = np.array(y, dtype=float, copy=True)
    k = q.shape[1]
    r = np.zeros((k, k))
    qty = np.zeros(k)
    for j in range(k):
        norm0 = math.sqrt(_dot(q[:, j], q[:, j]))
        for i in range(j):
            r[i, j] = _dot(q[:, i], q[:, j])
            q[:, j] -= r[i, j] * q[:, i]
        r[j, j] = math.sqrt(_dot(q[:, j], q[:, j]))
        if not r[j, j] > 1e-12 * norm0:
            return np.full(k, np.nan), r
        q[:, j] /= r[j, j]
        qty[j] = _dot(q[:, j], rhs)
        rhs -= qty[j] * q[:, j]
    return back_substitute(r, qty), r


def back_substitute(r: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with R x = b for upper-triangular R."""
    k = r.shape[0]
    x = np.zeros(k)
    for i in range(k - 1, -1, -1):
        x[i] = (b[i] - sum(r[i, j] * x[j] for j in range(i + 1, k))) / r[i, i]
    return x


def normal_inverse(r: np.ndarray) -> np.ndarray:
    """(aᵀa)⁻¹ = R⁻¹ R⁻ᵀ from the factor R of a."""
    k = r.shape[0]
    rinv = np.column_stack([back_substitute(r, np.eye(k)[:, j]) for j in range(k)])
    return np.array([[sum(rinv[i, m] * rinv[j, m] for m in range(k)) for j in range(k)] for i in range(k)])


def polyfit(x, y, deg: int, w=None) -> np.ndarray:
    """Coefficients, highest power first, minimising Σ (w_k (y_k − p(x_k)))², as ``np.polyfit``."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    w = np.ones_like(x) if w is None else np.asarray(w, float)
    vander = np.column_stack([x ** (deg - p) for p in range(deg + 1)])
    return solve(vander * w[:, None], y * w)[0]


def real_roots(coef) -> np.ndarray:
    """Real roots of the polynomial ``coef`` (highest power first, leading one non-zero):
    closed forms up to degree 2; higher degrees by ``np.roots`` (LAPACK), keeping roots
    whose imaginary part is under 1e-12, as for degree 2 here."""
    coef = np.asarray(coef, float)
    if coef.size <= 1:
        return np.array([])
    if coef.size == 2:
        return np.array([-coef[1] / coef[0]])
    if coef.size == 3:
        a, b, c = coef
        disc = b * b - 4.0 * a * c
        if disc < 0:  # a complex pair; a near-double root counts as real, as np.roots' would
            return np.array([-b / (2.0 * a)] * 2) if math.sqrt(-disc) / (2.0 * abs(a)) < 1e-12 else np.array([])
        q = -0.5 * (b + math.copysign(math.sqrt(disc), b))  # no cancellation between b and the root
        return np.sort(np.array([q / a, c / q]) if q != 0 else np.array([0.0, 0.0]))
    roots = np.roots(coef)
    return np.real(roots[np.abs(np.imag(roots)) < 1e-12])
