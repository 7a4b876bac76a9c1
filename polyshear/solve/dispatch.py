"""The contact solve: assemble the system, warm-start, and run the chosen preconditioned CG.

`solve_contacts` is the one place that picks the variant (``Settings.preconditioner``):
symmetric Gauss–Seidel (`polyshear.solve.gauss_seidel`), two-level
(`polyshear.solve.two_level`, falling back to Jacobi for a step whose coarse matrix cannot
be built) or Jacobi (`polyshear.solve.jacobi`). `contact_velocities` is what the step
loop calls; `solve_system` the Python entry for an already assembled system (tests,
benchmarks).
"""

from __future__ import annotations

import numba
import numpy as np

from polyshear.errors import InputError
from polyshear.solve.assembly import PairBuffers, contact_system
from polyshear.solve.gauss_seidel import solve_gauss_seidel
from polyshear.solve.jacobi import solve_jacobi
from polyshear.solve.two_level import SWEEPS, build_coarse, solve_two_level
from polyshear.solve.workspace import GAUSS_SEIDEL, TWO_LEVEL, settings, workspace

DEEP_OVERLAP = 3  # status codes of `contact_velocities` (the step loop's failure reasons)
NOT_CONVERGED = 4


@numba.njit(cache=True, error_model="numpy")
def solve_contacts(xy, box_length, shift, buffers, m, w, settings, space):
    """Solve D w - adjacency w = rhs from w in place, D = ``space.diag``, rhs = ``space.rhs``,
    the m contacts in ``buffers`` (`PairBuffers`; positions as x, y rows ``xy`` and the
    offset ``shift`` only for the two-level aggregates). Returns the CG iterations, or -1 if
    the solve did not converge.

    Parameters
    ----------
    xy : numpy.ndarray
        Positions as x, y rows (2, N).
    box_length, shift : float
        Box side and offset (two-level aggregates only).
    buffers : PairBuffers
        The contacts.
    m : int
        Number of contacts.
    w : numpy.ndarray
        Start and solution (N, 2), in place.
    settings : Settings
        The solver settings.
    space : Workspace
        System and scratch.

    Returns
    -------
    int
        CG iterations, or -1.
    """
    contact_i = buffers.contact_i[:m]
    contact_j = buffers.contact_j[:m]
    if settings.preconditioner == GAUSS_SEIDEL:
        return solve_gauss_seidel(contact_i, contact_j, space.diag, space.rhs, w, space, settings.tol,
                                  settings.max_iter)
    if settings.preconditioner == TWO_LEVEL and build_coarse(xy, box_length, shift, contact_i, contact_j,
                                                             space.diag, space.coarse):
        return solve_two_level(contact_i, contact_j, space.diag, space.rhs, w, space, SWEEPS, settings.tol,
                               settings.max_iter)
    return solve_jacobi(contact_i, contact_j, space.diag, space.rhs, w, space, settings.tol, settings.max_iter,
                        settings.jacobi)


@numba.njit(cache=True, error_model="numpy")
def contact_velocities(xy, shift, first, partners, model, buffers, scratch, w, warm, check_deep, settings, space):
    """Nonaffine velocities of the contact model at this configuration into ``w`` (N, 2).

    ``xy`` (2, N) holds the positions as x and y rows; (first, partners) the pair list;
    ``model`` an `assembly.Model`; ``buffers`` `PairBuffers` at least as long as the list;
    ``scratch`` (5, forces.BLOCK); ``warm`` the warm start (used if ``settings.warm_start``).
    The system goes to ``space.diag`` and ``space.rhs``. Returns (status, iterations):
    status 0, or ``DEEP_OVERLAP`` (only if ``check_deep``) or ``NOT_CONVERGED``.

    Parameters
    ----------
    xy, shift, first, partners, model, buffers, scratch
        The configuration and pair list, as above.
    w : numpy.ndarray
        Output velocities (N, 2).
    warm : numpy.ndarray
        Warm start (N, 2).
    check_deep : bool
        Report deep overlaps.
    settings : Settings
        Preconditioner, tolerance, iteration cap.
    space : Workspace
        Scratch.

    Returns
    -------
    status : int
        0, ``DEEP_OVERLAP`` or ``NOT_CONVERGED``.
    iterations : int
        CG iterations.
    """
    deep, m = contact_system(xy[0], xy[1], first, partners, model, shift, scratch, space.diag, space.rhs,
                             buffers.contact_i, buffers.contact_j)
    if check_deep and deep > 0:
        return DEEP_OVERLAP, 0
    for i in range(w.shape[0]):
        w[i, 0] = warm[i, 0] if settings.warm_start else 0.0
        w[i, 1] = warm[i, 1] if settings.warm_start else 0.0
    it = solve_contacts(xy, model.box_length, shift, buffers, m, w, settings, space)
    if it < 0:
        return NOT_CONVERGED, 0
    return 0, it


def solve_system(diag, rhs, contacts, warm, preconditioner: str, tol: float, *, max_iter: int = 20000,
                 positions=None, box_length: float = 0.0, shift: float = 0.0):
    """Solve (diag - adjacency) w = rhs under ``preconditioner`` from ``warm``; returns (w, iterations).

    ``diag`` (N,), ``rhs`` and ``warm`` (N, 2), ``contacts`` (m, 2) pairs i < j sorted as the
    pair list sorts them. The two-level preconditioner also needs the wrapped ``positions``
    (N, 2), the box side and the offset (its blocks); without them it is refused.
    Raises `InputError` if the solve does not converge in ``max_iter`` iterations.

    Parameters
    ----------
    diag : numpy.ndarray
        D (N,).
    rhs, warm : numpy.ndarray
        Right-hand side and start (N, 2).
    contacts : numpy.ndarray
        Pairs (m, 2).
    preconditioner : str
        A name of `PRECONDITIONERS`.
    tol : float
        Relative tolerance.
    max_iter : int
        Iteration cap.
    positions : numpy.ndarray, optional
        Wrapped positions (two-level only).
    box_length, shift : float
        Box side and offset (two-level only).

    Returns
    -------
    w : numpy.ndarray
        The solution (N, 2).
    iterations : int
    """
    diag = np.ascontiguousarray(diag, dtype=np.float64)
    n = len(diag)
    contacts = np.asarray(contacts, dtype=np.int64).reshape(-1, 2)
    if preconditioner == "two-level" and (positions is None or not box_length > 0):
        raise InputError("the two-level preconditioner needs the positions and the box side")
    m = len(contacts)
    buffers = PairBuffers(*(np.empty(max(m, 1), np.uint32) for _ in range(2)))
    buffers.contact_i[:m] = contacts[:, 0]
    buffers.contact_j[:m] = contacts[:, 1]
    space = workspace(preconditioner, n, box_length)
    space.diag[:] = diag
    space.rhs[:] = rhs
    xy = np.ascontiguousarray(np.asarray(positions, dtype=np.float64).T) if positions is not None else np.zeros((2, n))
    w = np.array(warm, dtype=np.float64)
    it = solve_contacts(xy, float(box_length), float(shift), buffers, m, w, settings(preconditioner, tol, max_iter),
                        space)
    if it < 0:
        raise InputError(f"the {preconditioner} solve did not converge in {max_iter} iterations")
    return w, int(it)
