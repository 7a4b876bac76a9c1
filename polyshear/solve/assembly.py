"""Assembly of the contact solve's system, in the same pass over the pair list as the forces.

With b = 1 the force balance of the contact model, written for the nonaffine velocity w,
is A w = rhs with A = D - adjacency, D = diag(b0 + z_i) (z_i the contacts of disk i) and
rhs_i = F_i + γ̇ Σ_j Δy_ji x̂ (`polyshear.dynamics`). Only touching pairs enter, in list
order, so the system does not depend on when the list was built.

``Model`` holds what the assembly needs besides the positions and the pair list;
``PairBuffers`` the per-pair scratch of the step loop: the contacts (i, j) in list order, uint32.
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from polyshear import forces as forces_module

# radii (N,), box side L, law code (forces.LAWS), background drag b0 (units of b), strain rate γ̇
Model = namedtuple("Model", "radii box_length law b0 rate")
PairBuffers = namedtuple("PairBuffers", "contact_i contact_j")
Model.__doc__ = """The contact model's constants.

Parameters
----------
radii : numpy.ndarray
    Radii (N,) in ⟨R⟩.
box_length : float
    Box side L.
law : int
    Contact law code (`polyshear.forces.LAWS`).
b0 : float
    Background drag in units of b.
rate : float
    Strain rate γ̇ (1/τ).
"""
PairBuffers.__doc__ = """The contacts of one step (uint32 arrays, one slot per listed pair).

Parameters
----------
contact_i, contact_j : numpy.ndarray
    The touching pairs in list order.
"""


@numba.njit(cache=True)
def pair_buffers(count):
    """`PairBuffers` for ``count`` pairs (allocated only when a list is built).

    Parameters
    ----------
    count : int
        Pairs in the list.

    Returns
    -------
    PairBuffers
    """
    m = max(count, 1)
    return PairBuffers(np.empty(m, dtype=np.uint32), np.empty(m, dtype=np.uint32))


@numba.njit(cache=True, error_model="numpy")
def contact_system(x, y, first, partners, model, shift, scratch, diag, rhs, contact_i, contact_j):
    """The solve's system in one pass over the listed pairs (first[p], partners[p]):
    diagonal b0 + z_i (N,) into ``diag``, right-hand side F_i + γ̇ Σ_j Δy_ji x̂ (N, 2) into
    ``rhs`` and the touching pairs in list order into contact_i/j. Returns (pairs
    overlapping by more than half σ, number of contacts m).

    Positions and ``scratch`` (5, forces.BLOCK) as in `forces.list_forces`. Per pair, the
    force and the shear term enter the right-hand side together, F_ij - γ̇ (y_i - y_j) x̂ on
    i and its opposite on j; a pair that does not touch adds exact zeros and is not kept.
    (Why in the force pass: docs/performance.md, "Step cost".)

    Parameters
    ----------
    x, y : numpy.ndarray
        Wrapped positions (N,).
    first, partners : numpy.ndarray
        The pair list.
    model : Model
        Radii, box, law, b0, γ̇.
    shift : float
        Lees–Edwards offset.
    scratch : numpy.ndarray
        (5, forces.BLOCK) scratch.
    diag, rhs : numpy.ndarray
        Outputs (N,) and (N, 2).
    contact_i, contact_j : numpy.ndarray
        Outputs: the touching pairs.

    Returns
    -------
    deep : int
        Pairs overlapping by more than half σ.
    m : int
        Contacts written.
    """
    radii = model.radii
    box_length = model.box_length
    law = model.law
    rate = model.rate
    n = diag.shape[0]
    total = rhs.reshape(2 * n).view(np.complex128)
    for i in range(n):
        diag[i] = model.b0
        total[i] = 0.0
    dx, dy, sigma, fx, fy = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    block = scratch.shape[1]
    count = partners.shape[0]
    deep = 0
    m = 0
    for p0 in range(0, count, block):
        size = min(block, count - p0)
        forces_module.gather_block(x, y, radii, first, partners, p0, size, dx, dy, sigma)
        deep += forces_module.block_terms(dx, dy, sigma, size, box_length, shift, law, fx, fy)
        for q in range(size):
            i = first[p0 + q]
            j = partners[p0 + q]
            touch = sigma[q]
            f = complex(fx[q] - rate * dy[q] * touch, fy[q])
            total[i] += f
            total[j] -= f
            diag[i] += touch
            diag[j] += touch
            contact_i[m] = i  # written always, kept only if touching: no branch
            contact_j[m] = j
            m += touch > 0.0
    return deep, m
