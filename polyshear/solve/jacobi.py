"""Conjugate gradients under the Jacobi preconditioner M = D, for the contact solve.

The system is A w = rhs, A = D - adjacency (`polyshear.solve.assembly`), both columns
(x, y) of w at once. An iteration is four passes: the contacts (A p = D p - adjacency p),
p·Ap, the w / r update with the norms, and the new direction together with the diagonal
part of the next A p. What it costs against the other preconditioners:
docs/performance.md, "Preconditioners".
"""

from __future__ import annotations

import math

import numba

from polyshear.solve.adjacency import subtract_adjacency


@numba.njit(cache=True, error_model="numpy")
def solve_jacobi(contact_i, contact_j, diag, rhs, w, space, tol, max_iter, jacobi):
    """Jacobi-preconditioned CG for D w - adjacency w = rhs (b = 1), from w in place.

    Stops at ‖r‖ <= tol·‖rhs‖. Returns the iteration count, or -1 if it did not converge.
    ``space`` is a `polyshear.solve.workspace.Workspace` (its residual, direction, product
    and inverse are scratch). ``jacobi=False`` (plain CG) is only there to measure what the
    preconditioner buys.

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
    jacobi : bool
        Precondition (False: plain CG).

    Returns
    -------
    int
        Iterations, or -1.
    """
    residual = space.residual
    direction = space.direction
    product = space.product
    inverse = space.inverse
    n = w.shape[0]
    norm_rhs2 = 0.0
    for i in range(n):
        norm_rhs2 += rhs[i, 0] * rhs[i, 0] + rhs[i, 1] * rhs[i, 1]
        inverse[i] = 1.0 / diag[i] if jacobi else 1.0
        product[i, 0] = diag[i] * w[i, 0]
        product[i, 1] = diag[i] * w[i, 1]
    if norm_rhs2 == 0.0:
        w[:, :] = 0.0
        return 0
    goal2 = tol * tol * norm_rhs2
    subtract_adjacency(contact_i, contact_j, w, product)
    r2 = 0.0
    rz = 0.0
    for i in range(n):
        for a in range(2):
            r = rhs[i, a] - product[i, a]
            residual[i, a] = r
            direction[i, a] = r * inverse[i]
            product[i, a] = diag[i] * direction[i, a]
            r2 += r * r
            rz += r * r * inverse[i]
    if r2 <= goal2:
        return 0
    for it in range(1, max_iter + 1):
        subtract_adjacency(contact_i, contact_j, direction, product)
        pap = 0.0
        for i in range(n):
            pap += direction[i, 0] * product[i, 0] + direction[i, 1] * product[i, 1]
        step = rz / pap
        r2 = 0.0
        rz_new = 0.0
        for i in range(n):
            for a in range(2):
                w[i, a] += step * direction[i, a]
                r = residual[i, a] - step * product[i, a]
                residual[i, a] = r
                r2 += r * r
                rz_new += r * r * inverse[i]
        if r2 <= goal2:
            return it
        if not math.isfinite(r2):
            return -1
        beta = rz_new / rz
        rz = rz_new
        for i in range(n):
            for a in range(2):
                d = residual[i, a] * inverse[i] + beta * direction[i, a]
                direction[i, a] = d
                product[i, a] = diag[i] * d
    return -1
