"""Conjugate gradients under the symmetric Gauss–Seidel preconditioner, for the contact solve.

The system is A w = rhs with A = D - adjacency (`polyshear.solve.assembly`: D = diag(b0 + z_i),
one -1 per contact and side, b = 1), for both columns (x, y) of w at once. Split A = D + L
+ U into its diagonal and strictly lower and upper parts in disk-index order, C = D + L
(so Cᵀ = D + U). The preconditioner is symmetric Gauss–Seidel (SSOR at ω = 1),

    M = C D⁻¹ Cᵀ ,

a fixed SPD operator, so PCG stays valid, and its bits depend only on the contacts.
Since M⁻¹A = C⁻ᵀ D C⁻¹ A is similar to D Â with Â = C⁻¹ A C⁻ᵀ, PCG under M is PCG on Â
with D in the place of M⁻¹. It is run in those variables (Eisenstat 1981, "Efficient
implementation of a class of preconditioned conjugate gradient methods", SIAM J. Sci.
Stat. Comput. 2, 1), because then an iteration needs no product with A:

    t = C⁻ᵀ p̂ ,   Â p̂ = t + C⁻¹ (p̂ - D t) ,   w += α t ,   r̂ -= α Â p̂ ,

two triangular solves over the contacts and passes over the disks. The stopping rule is
the other preconditioners' (‖r‖ <= tol·‖rhs‖, r = rhs - A w), with r = C r̂ one more pass
over the contacts: ‖r‖² is predicted as κ ρ (ρ = r̂ᵀ D r̂, κ their ratio at the last
check) and r is formed only once the prediction meets the goal (cheaper than carrying r
along: docs/performance.md, "Preconditioners").

Both triangular solves are flat loops over the contacts in list order (i ascending, j
ascending within a row), each row's value recomputed from its finished sum where it is
used: the forward one walks the list from the start and scatters (h_j += ... h_i), the
backward one walks it from the end and gathers (g_i += ... g_j). Walked from the end, the
list adds each g_i's terms in decreasing j, the order of a copy grouped by j walked from
the end, so the bits are those of that transposed sweep without building the copy
(docs/performance.md, "Preconditioners"). A loop over rows with short variable trip
counts mispredicts (measured slower, same section).

``GaussSeidelSpace``: the solver's vectors (5, N, 2).

Vectors are (N, 2) float64 handled as complex128 (x + iy): one 16-byte access per disk,
componentwise the same arithmetic.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

GaussSeidelSpace = namedtuple("GaussSeidelSpace", "vectors")


def gauss_seidel_space(n: int) -> GaussSeidelSpace:
    """Scratch of the Gauss–Seidel solve for n disks (n = 0: not used)."""
    return GaussSeidelSpace(np.zeros((5, n, 2)))


@numba.njit(cache=True, error_model="numpy")
def solve_gauss_seidel(contact_i, contact_j, diag, rhs, w, space, tol, max_iter):
    """PCG under symmetric Gauss–Seidel for D w - adjacency w = rhs, from w in place.

    The contacts are sorted as the pair list sorts them (i ascending, then j). Stops at
    ‖r‖ <= tol·‖rhs‖ (r = C r̂ from the recursively updated r̂); returns the iteration
    count, or -1 if it did not converge. ``space`` is a `polyshear.solve.workspace.Workspace`:
    ``space.inverse`` (N,) receives 1 / diag, ``space.gauss_seidel.vectors`` is scratch.

    Parameters
    ----------
    contact_i, contact_j : numpy.ndarray
        The m contacts.
    diag : numpy.ndarray
        D (N,).
    rhs : numpy.ndarray
        Right-hand side (N, 2).
    w : numpy.ndarray
        Start and solution (N, 2), in place.
    space : Workspace
        Scratch.
    tol : float
        Relative tolerance.
    max_iter : int
        Iteration cap.

    Returns
    -------
    int
        Iterations, or -1.
    """
    inverse = space.inverse
    vectors = space.gauss_seidel.vectors
    n = w.shape[0]
    m = contact_i.shape[0]
    x = w.reshape(2 * n).view(np.complex128)
    b = rhs.reshape(2 * n).view(np.complex128)
    flat = vectors.reshape(vectors.size).view(np.complex128)
    rh = flat[0:n]  # r̂ = C⁻¹ r
    ph = flat[n:2 * n]  # the direction p̂
    t = flat[2 * n:3 * n]  # C⁻ᵀ p̂; scratch for r = C r̂ in a check
    g = flat[3 * n:4 * n]  # backward sums: t_i = (p̂_i + g_i) / d_i
    h = flat[4 * n:5 * n]  # forward sums, then Â p̂
    norm_rhs2 = 0.0
    for i in range(n):
        norm_rhs2 += b[i].real * b[i].real + b[i].imag * b[i].imag
        inverse[i] = 1.0 / diag[i]
        rh[i] = b[i] - diag[i] * x[i]  # r = rhs - A w, held in r̂ until C⁻¹ is applied
        g[i] = 0.0
        h[i] = 0.0
    if norm_rhs2 == 0.0:
        for i in range(n):
            x[i] = 0.0
        return 0
    goal2 = tol * tol * norm_rhs2
    for c in range(m):
        i = contact_i[c]
        j = contact_j[c]
        rh[i] += x[j]
        rh[j] += x[i]
    r2 = 0.0
    for i in range(n):
        r2 += rh[i].real * rh[i].real + rh[i].imag * rh[i].imag
    if r2 <= goal2:
        return 0
    # r̂ = C⁻¹ r in place, ρ = r̂ᵀ D r̂, p̂ = D r̂
    for c in range(m):
        i = contact_i[c]
        a = inverse[i]
        v = rh[i] + h[i]
        h[contact_j[c]] += complex(v.real * a, v.imag * a)
    rho = 0.0
    for i in range(n):
        a = inverse[i]
        v = rh[i] + h[i]
        v0 = v.real * a
        v1 = v.imag * a
        rh[i] = complex(v0, v1)
        ph[i] = complex(diag[i] * v0, diag[i] * v1)
        h[i] = 0.0
        rho += diag[i] * (v0 * v0 + v1 * v1)
    # ‖r‖² is predicted as κ ρ, κ the ratio at the last check; r = C r̂ is formed (one
    # more pass over the contacts) only when the prediction meets the goal
    ratio = r2 / rho
    for it in range(1, max_iter + 1):
        # backward: t = C⁻ᵀ p̂, i.e. t_i = (p̂_i + Σ_{j>i} t_j) / d_i; g_j is final here (row j > i
        # came earlier in this walk)
        for c in range(m - 1, -1, -1):
            j = contact_j[c]
            a = inverse[j]
            v = ph[j] + g[j]
            g[contact_i[c]] += complex(v.real * a, v.imag * a)
        # forward: y = C⁻¹ (p̂ - D t) = C⁻¹ (-g)
        for c in range(m):
            i = contact_i[c]
            a = inverse[i]
            v = h[i] - g[i]
            h[contact_j[c]] += complex(v.real * a, v.imag * a)
        # t and Â p̂ = t + y (into h), p̂ · Â p̂
        pq = 0.0
        for i in range(n):
            a = inverse[i]
            pg = ph[i] + g[i]
            hg = h[i] - g[i]
            t0 = pg.real * a
            t1 = pg.imag * a
            q0 = t0 + hg.real * a
            q1 = t1 + hg.imag * a
            t[i] = complex(t0, t1)
            h[i] = complex(q0, q1)
            pq += ph[i].real * q0 + ph[i].imag * q1
        step = rho / pq
        # w += α t, r̂ -= α Â p̂; the sums zeroed for the next iteration
        rho_new = 0.0
        for i in range(n):
            x[i] += complex(step * t[i].real, step * t[i].imag)
            v0 = rh[i].real - step * h[i].real
            v1 = rh[i].imag - step * h[i].imag
            rh[i] = complex(v0, v1)
            g[i] = 0.0
            h[i] = 0.0
            rho_new += diag[i] * (v0 * v0 + v1 * v1)
        if not math.isfinite(rho_new):
            return -1
        if ratio * rho_new <= goal2:
            r2 = _residual_norm2(contact_i, contact_j, diag, rh, t)
            if r2 <= goal2:
                return it
            ratio = r2 / rho_new
        beta = rho_new / rho
        rho = rho_new
        for i in range(n):
            d = diag[i]
            ph[i] = complex(d * rh[i].real + beta * ph[i].real, d * rh[i].imag + beta * ph[i].imag)
    return -1


@numba.njit(cache=True, error_model="numpy")
def _residual_norm2(contact_i, contact_j, diag, rh, scratch):
    """‖C r̂‖², the residual's norm from r̂; ``scratch`` (N,) complex (overwritten with L r̂)."""
    n = rh.shape[0]
    for i in range(n):
        scratch[i] = 0.0
    for c in range(contact_i.shape[0]):
        scratch[contact_j[c]] -= rh[contact_i[c]]
    r2 = 0.0
    for i in range(n):
        d = diag[i]
        r0 = d * rh[i].real + scratch[i].real
        r1 = d * rh[i].imag + scratch[i].imag
        r2 += r0 * r0 + r1 * r1
    return r2
