"""Conjugate gradients under the two-level preconditioner: Jacobi plus a coarse correction.

The fine system is A w = rhs, A = D - adjacency (`polyshear.solve.assembly`). Aggregates
are the square blocks of a g x g grid over the box (side ~``BLOCK_SIDE`` <R>), disk i
belonging to the block holding its wrapped position, so the aggregates depend only on the
state. With P the (N, g²) 0/1 aggregate matrix the preconditioner is additive,

    M⁻¹ r = D⁻¹ r + P S Pᵀ r ,   A_c = Pᵀ A P (g², g²),

S a fixed number (``SWEEPS``) of symmetric Gauss–Seidel sweep pairs on A_c from zero: a
fixed linear SPD operator, so plain PCG stays valid and the bits depend only on the state.
A_c is rebuilt at every solve (one pass over the disks, one over the contacts). Its rows
are kept in ``SLOTS`` neighbour slots; if a row does not fit, two blocks share an offset
key range, or g < MIN_GRID, the solve uses Jacobi for that step (decided by the state
alone). Its cost and iterations: docs/performance.md, "Preconditioners".

``CoarseSpace`` (G = g²): aggregate (N,) int64, block coordinates (2, N) int64, inverse
coarse diagonal (G,), slot neighbours (G, SLOTS) int64 and weights (G, SLOTS), slot
counts (G,) int64, per-key link counts (G, KEYS) int32 and the bit mask of keys in use
(G,) int64 (both zero between builds), coarse vectors r_c and x_c (G, 2) (r_c zero
between solves).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from polyshear.solve.adjacency import subtract_adjacency

BLOCK_SIDE = 8.0  # <R>: ~17 disks per block at φ = 0.93 (docs/performance.md, "Preconditioners")
SLOTS = 25  # a block's neighbours: offsets (Δbx, Δby) in [-2, 2]², more only past the y boundary
KEYS = 35  # offset keys (Δbx + 3) * 5 + (Δby + 2), Δbx in [-3, 3], Δby in [-2, 2]
MIN_GRID = 8  # blocks per side below which two offsets could name one block: Jacobi instead
SWEEPS = 1  # symmetric Gauss–Seidel sweep pairs of the coarse solve (2 saves too few iterations to pay)

CoarseSpace = namedtuple("CoarseSpace",
                         "aggregate block_xy inverse_diag slot_block slot_weight slot_count links used rc xc")


def grid_side(box_length: float, side: float = BLOCK_SIDE) -> int:
    """Blocks per box side g (>= 1)."""
    return max(1, int(box_length / side))


def coarse_space(n: int, box_length: float) -> CoarseSpace:
    """Scratch arrays of the two-level preconditioner for n disks in a box of side L."""
    blocks = grid_side(box_length) ** 2
    return CoarseSpace(np.zeros(n, dtype=np.int64), np.zeros((2, n), dtype=np.int64), np.zeros(blocks),
                       np.zeros((blocks, SLOTS), dtype=np.int64), np.zeros((blocks, SLOTS)),
                       np.zeros(blocks, dtype=np.int64), np.zeros((blocks, KEYS), dtype=np.int32),
                       np.zeros(blocks, dtype=np.int64), np.zeros((blocks, 2)), np.zeros((blocks, 2)))


@numba.njit(cache=True, inline="always")
def _centred(d, g, half):
    """d mod g in [-half, g - half) for |d| < 2g, without branches."""
    d = d + g if d < -half else d
    d = d + g if d < -half else d
    d = d - g if d >= g - half else d
    d = d - g if d >= g - half else d
    return d


@numba.njit(cache=True, error_model="numpy")
def build_coarse(xy, box_length, shift, contact_i, contact_j, diag, space):
    """Aggregates of the disks (positions as x, y rows ``xy``, Lees–Edwards offset ``shift``)
    and A_c = Pᵀ A P into the `CoarseSpace` ``space``. Returns False (use Jacobi) if
    g < MIN_GRID or a row does not fit its slots.

    A neighbouring block is found without searching: its offset (Δbx, Δby) from the
    block, Δby in [-2, 2] (contacts are shorter than 2 blocks) and Δbx in [-3, 3] once
    the image offset s is taken off for contacts across the y boundary, is one of KEYS
    keys of a per-block count table (zeroed after use); an offset outside those ranges
    means Jacobi for this step. The weights are integer counts (exact in any
    order) and the slots are filled in key order, so A_c depends only on the state.
    """
    aggregate = space.aggregate
    block_xy = space.block_xy
    cdiag = space.inverse_diag
    slot_block = space.slot_block
    slot_weight = space.slot_weight
    slot_count = space.slot_count
    links = space.links
    used = space.used
    blocks = cdiag.shape[0]
    g = int(math.sqrt(blocks) + 0.5)
    if g < MIN_GRID:
        return False
    half = g // 2
    scale = g / box_length
    shift_blocks = int(shift * scale)
    for a in range(blocks):
        cdiag[a] = 0.0
    for i in range(aggregate.shape[0]):
        bx = min(int(xy[0, i] * scale), g - 1)
        by = min(int(xy[1, i] * scale), g - 1)
        block_xy[0, i] = bx
        block_xy[1, i] = by
        a = bx * g + by
        aggregate[i] = a
        cdiag[a] += diag[i]
    far = 0
    for c in range(contact_i.shape[0]):
        i = contact_i[c]
        j = contact_j[c]
        a = aggregate[i]
        b = aggregate[j]
        if a == b:  # (faster than sending these through the key table as offset (0, 0))
            cdiag[a] -= 2.0
            continue
        dby = _centred(block_xy[1, j] - block_xy[1, i], g, half)
        ybj = block_xy[1, i] + dby
        # across the y boundary the neighbour's image sits s further along x
        dbx = _centred(block_xy[0, j] - block_xy[0, i] - shift_blocks * (ybj < 0) + shift_blocks * (ybj >= g), g, half)
        far += (dbx < -3) + (dbx > 3) + (dby < -2) + (dby > 2)
        key = (min(max(dbx, -3), 3) + 3) * 5 + min(max(dby, -2), 2) + 2
        links[a, key] += 1
        used[a] |= 1 << key
        links[b, KEYS - 1 - key] += 1  # the offset seen from b is the opposite one
        used[b] |= 1 << (KEYS - 1 - key)
    ok = far == 0
    for a in range(blocks):  # compact each row in key order, leaving the key table zeroed
        bx = a // g
        by = a - bx * g
        count = 0
        mask = used[a]
        used[a] = 0
        for key in range(KEYS):
            if not (mask >> key) & 1:
                continue
            n_links = links[a, key]
            links[a, key] = 0
            if count == slot_block.shape[1]:
                ok = False
            if not ok:
                continue
            dbx = key // 5 - 3
            dby = key - (key // 5) * 5 - 2
            yb = by + dby
            xb = (bx + dbx + shift_blocks * (yb < 0) - shift_blocks * (yb >= g)) % g
            slot_block[a, count] = xb * g + (yb % g)
            slot_weight[a, count] = -float(n_links)
            count += 1
        slot_count[a] = count
        # kept inverted for the sweeps; an empty block has r_c = 0, any value will do
        cdiag[a] = 1.0 / cdiag[a] if cdiag[a] != 0.0 else 1.0
    return ok


@numba.njit(cache=True, error_model="numpy")
def _coarse_sweep(cdiag, slot_block, slot_weight, slot_count, rc, xc, a):
    s0 = rc[a, 0]
    s1 = rc[a, 1]
    for k in range(slot_count[a]):
        b = slot_block[a, k]
        s0 -= slot_weight[a, k] * xc[b, 0]
        s1 -= slot_weight[a, k] * xc[b, 1]
    xc[a, 0] = s0 * cdiag[a]
    xc[a, 1] = s1 * cdiag[a]


@numba.njit(cache=True, error_model="numpy")
def coarse_solve(space, sweeps):
    """x_c = S r_c on the coarse vectors of the `CoarseSpace` ``space`` (r_c = Pᵀ r, filled
    by the caller); r_c is zeroed for the next restriction."""
    cdiag = space.inverse_diag
    rc = space.rc
    xc = space.xc
    blocks = cdiag.shape[0]
    for a in range(blocks):
        xc[a, 0] = 0.0
        xc[a, 1] = 0.0
    for _ in range(sweeps):
        for a in range(blocks):
            _coarse_sweep(cdiag, space.slot_block, space.slot_weight, space.slot_count, rc, xc, a)
        for a in range(blocks - 1, -1, -1):
            _coarse_sweep(cdiag, space.slot_block, space.slot_weight, space.slot_count, rc, xc, a)
    for a in range(blocks):
        rc[a, 0] = 0.0
        rc[a, 1] = 0.0


@numba.njit(cache=True, error_model="numpy")
def precondition(r, inverse, space, sweeps, z):
    """z = D⁻¹ r + P S Pᵀ r (module doc); ``inverse`` (N,) = 1 / diag. Returns r·z."""
    aggregate = space.aggregate
    rc = space.rc
    for i in range(r.shape[0]):
        a = aggregate[i]
        rc[a, 0] += r[i, 0]
        rc[a, 1] += r[i, 1]
    coarse_solve(space, sweeps)
    return prolong(r, inverse, aggregate, space.xc, z)


@numba.njit(cache=True, error_model="numpy")
def prolong(r, inverse, aggregate, xc, z):
    """z = D⁻¹ r + P x_c; returns r·z."""
    rz = 0.0
    for i in range(r.shape[0]):
        a = aggregate[i]
        z0 = r[i, 0] * inverse[i] + xc[a, 0]
        z1 = r[i, 1] * inverse[i] + xc[a, 1]
        z[i, 0] = z0
        z[i, 1] = z1
        rz += r[i, 0] * z0 + r[i, 1] * z1
    return rz


@numba.njit(cache=True, error_model="numpy")
def solve_two_level(contact_i, contact_j, diag, rhs, w, space, sweeps, tol, max_iter):
    """CG for the same system as `polyshear.solve.jacobi.solve_jacobi` under the two-level
    preconditioner, ``space.coarse`` already built for these contacts (`build_coarse`);
    same stopping rule and return value. ``space`` is a `polyshear.solve.workspace.Workspace`.
    The restriction Pᵀ r is summed in the residual update pass.

    Parameters
    ----------
    contact_i, contact_j, diag, rhs, w, space, tol, max_iter
        As in `polyshear.solve.jacobi.solve_jacobi`.
    sweeps : int
        Sweeps of the coarse solve.

    Returns
    -------
    int
        Iterations, or -1.
    """
    residual = space.residual
    direction = space.direction
    product = space.product
    preconditioned = space.preconditioned
    inverse = space.inverse
    coarse = space.coarse
    aggregate = coarse.aggregate
    rc = coarse.rc
    xc = coarse.xc
    n = w.shape[0]
    norm_rhs2 = 0.0
    for i in range(n):
        norm_rhs2 += rhs[i, 0] * rhs[i, 0] + rhs[i, 1] * rhs[i, 1]
        inverse[i] = 1.0 / diag[i]
        product[i, 0] = diag[i] * w[i, 0]
        product[i, 1] = diag[i] * w[i, 1]
    if norm_rhs2 == 0.0:
        w[:, :] = 0.0
        return 0
    goal2 = tol * tol * norm_rhs2
    subtract_adjacency(contact_i, contact_j, w, product)
    r2 = 0.0
    for i in range(n):
        for a in range(2):
            r = rhs[i, a] - product[i, a]
            residual[i, a] = r
            r2 += r * r
    if r2 <= goal2:
        return 0
    rz = precondition(residual, inverse, coarse, sweeps, preconditioned)
    for i in range(n):
        for a in range(2):
            direction[i, a] = preconditioned[i, a]
            product[i, a] = diag[i] * preconditioned[i, a]
    for it in range(1, max_iter + 1):
        subtract_adjacency(contact_i, contact_j, direction, product)
        pap = 0.0
        for i in range(n):
            pap += direction[i, 0] * product[i, 0] + direction[i, 1] * product[i, 1]
        step = rz / pap
        r2 = 0.0
        for i in range(n):
            g = aggregate[i]
            for a in range(2):
                w[i, a] += step * direction[i, a]
                r = residual[i, a] - step * product[i, a]
                residual[i, a] = r
                rc[g, a] += r
                r2 += r * r
        if r2 <= goal2 or not math.isfinite(r2):
            coarse_solve(coarse, 0)  # leave r_c zeroed
            return it if r2 <= goal2 else -1
        coarse_solve(coarse, sweeps)
        rz_new = prolong(residual, inverse, aggregate, xc, preconditioned)
        beta = rz_new / rz
        rz = rz_new
        for i in range(n):
            for a in range(2):
                d = preconditioned[i, a] + beta * direction[i, a]
                direction[i, a] = d
                product[i, a] = diag[i] * d
    return -1
