"""Numba kernels: Lees–Edwards cell lists and D²_min (the pair binning: `polyshear.analysis.binning`).

Plain loops, no Python per pair. Arrays (float64 unless said):

- ``pos`` (N, 2): window-start positions wrapped into [0, L)²; ``shift`` the reduced
  Lees–Edwards offset of that frame; ``disp`` (N, 2): nonaffine displacements.
- Reference classes in CSR form: the classes of disk i are
  ``class_idx[class_ptr[i]:class_ptr[i + 1]]`` (int64), so one pass over the pairs fills
  every reference range at once (a disk may belong to several ranges).
- Accumulators are flat float64 arrays, added to in place (sums over frames and pairs),
  channels interleaved so that one pair's add touches one cache line: polar in the C
  order of ``(C, n_r, n_theta, 3)`` = [pair count, Σ v·r̂, Σ sin 2θ]; Cartesian in the C
  order of ``(C_xy, n_xy, n_xy, 3)`` = [count, Σ v_x, Σ v_y], for the first ``C_xy``
  classes only. Both grids take pairs with 0 < r < r_max (the Cartesian one those of
  them with |x|, |y| < xy_extent ≤ r_max). Counts are floats (exact below 2⁵³).

Cell traversal: the box is cut into nc × nc cells of side L/nc. For a disk i and a search
radius rv (= r_max for the binning) we visit the rows of cells spanning [y_i − rv, y_i + rv] in unwrapped row
index; a row reached across the top (bottom) boundary holds images shifted by +s (−s),
so its x range is taken around x_i ∓ s. Every visited cell carries its own image vector,
so the separation is computed exactly, never folded; with rv ≤ L/2 at most one image of
each j lies within rv (every lattice vector of the sheared box is at least L long), so no
pair is counted twice (a row whose span is wider than the box visits some disks as two
images, and only one of them can lie within rv). Both kernels widen the bounds of the
cells they visit by 1e-9 L against the rounding of the cell assignment.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from polyshear.errors import InputError
from polyshear.neighbors import counting_sort

NEIGHBOUR_CAP = 4096  # D²_min neighbours per disk kept in the kernel's buffer

@numba.njit(cache=True, nogil=True)
def build_cells(pos, box_length, nc):
    """Particles sorted into nc × nc cells (`neighbors.counting_sort`): (cell_start (nc²+1,), order (N,))."""
    n = pos.shape[0]
    cell = np.empty(n, dtype=np.int64)
    for i in range(n):
        if not (0.0 <= pos[i, 0] < box_length and 0.0 <= pos[i, 1] < box_length):  # NaN fails too
            raise InputError("positions must be finite and wrapped into [0, box_length)^2")
        cx = min(int(pos[i, 0] * nc / box_length), nc - 1)
        cy = min(int(pos[i, 1] * nc / box_length), nc - 1)
        cell[i] = cy * nc + cx
    order = np.empty(n, dtype=np.int64)
    return counting_sort(cell, nc * nc, order), order


@numba.njit(cache=True, nogil=True, inline="always")
def floor_div(i, inv_n):
    """i // n for small whole i, n from 1/n: (i + ½)/n lies at least 1/(2n) from a whole
    number, so the rounded product floors right; a multiply instead of an int64 division."""
    return int(math.floor((i + 0.5) * inv_n))


SLACK = 1e-9  # of L: the reach's cell bounds are widened by this against the cell assignment's rounding


@numba.njit(cache=True, nogil=True, inline="always")
def reach_rows(y, rv, cs, slack):
    """Unwrapped rows (lo, hi) of cells of side cs that a disk at height y reaches within rv."""
    return int(math.floor((y - rv - slack) / cs)), int(math.floor((y + rv + slack) / cs))


@numba.njit(cache=True, nogil=True, inline="always")
def reach_columns(ry_u, x, y, rv, cs, slack):
    """Unwrapped columns (lo, hi) of row ry_u under the chord of the circle of radius rv
    around (x, y) at the row's nearest height, widened by slack; hi < lo for a row beyond
    rv. No cell margin: the cells left out hold no disk within rv."""
    band_lo = ry_u * cs - y
    dymin = max(max(band_lo, -(band_lo + cs)) - slack, 0.0)  # never above a disk's |dy| there
    if dymin * dymin > rv * rv:
        return 0, -1
    half = math.sqrt(rv * rv - dymin * dymin) + slack
    return int(math.floor((x - half) / cs)), int(math.floor((x + half) / cs))


@numba.njit(cache=True, nogil=True)
def d2min_frame(pos, disp, radius, box_length, shift, factor, nc, out, n_neigh):
    """Falk–Langer D²_min of every disk, per neighbour; fills out (N,) and n_neigh (N,).

    Neighbours j of i: window-start distance < factor·(R_i + R_j). With d0 the start
    separation and d1 = d0 + (disp_j − disp_i) the end one (disp: nonaffine
    displacements with the window-start y, so the affine part is absorbed by J), the
    best local affine map J = X Y⁻¹ (X = Σ d1 d0ᵀ, Y = Σ d0 d0ᵀ) leaves
    D²_min = Σ |d1 − J d0|² / n_i. NaN when n_i < 3 or Y is singular.
    """
    n = pos.shape[0]
    if not 0.0 <= shift < box_length:
        raise InputError("Lees-Edwards offset must be finite and in [0, box_length)")
    start, order = build_cells(pos, box_length, nc)
    cs = box_length / nc
    inv_nc = 1.0 / nc
    r_big = 0.0
    for i in range(n):
        if not 0.0 < radius[i] < box_length:
            raise InputError("radii must be finite and > 0")
        r_big = max(r_big, radius[i])
    cap = NEIGHBOUR_CAP
    nb = np.empty(cap, dtype=np.int64)
    d0 = np.empty((cap, 2))
    # only the cells that can hold a neighbour, in the same order (docs/performance.md,
    # "D²_min's cells")
    slack = SLACK * box_length
    for i in range(n):
        xi, yi = pos[i, 0], pos[i, 1]
        rv = factor * (radius[i] + r_big)
        cnt = 0
        row_lo, row_hi = reach_rows(yi, rv, cs, slack)
        for ry_u in range(row_lo, row_hi + 1):
            cross = floor_div(ry_u, inv_nc)
            ry = ry_u - cross * nc
            col_lo, col_hi = reach_columns(ry_u, xi - cross * shift, yi, rv, cs, slack)
            for rx_u in range(col_lo, col_hi + 1):
                m = floor_div(rx_u, inv_nc)
                cell = ry * nc + (rx_u - m * nc)
                for k in range(start[cell], start[cell + 1]):
                    j = order[k]
                    if j == i:
                        continue
                    dx = pos[j, 0] + m * box_length + cross * shift - xi
                    dy = pos[j, 1] + cross * box_length - yi
                    cut = factor * (radius[i] + radius[j])
                    if dx * dx + dy * dy < cut * cut:
                        if cnt < cap:
                            nb[cnt] = j
                            d0[cnt, 0] = dx
                            d0[cnt, 1] = dy
                        cnt += 1
        n_neigh[i] = cnt  # > cap tells the wrapper the buffer overflowed
        if cnt < 3 or cnt > cap:
            out[i] = np.nan
            continue
        x00 = x01 = x10 = x11 = y00 = y01 = y11 = 0.0
        for q in range(cnt):
            j = nb[q]
            a0, a1 = d0[q, 0], d0[q, 1]
            b0 = a0 + disp[j, 0] - disp[i, 0]
            b1 = a1 + disp[j, 1] - disp[i, 1]
            x00 += b0 * a0
            x01 += b0 * a1
            x10 += b1 * a0
            x11 += b1 * a1
            y00 += a0 * a0
            y01 += a0 * a1
            y11 += a1 * a1
        det = y00 * y11 - y01 * y01
        if det <= 1e-12 * (y00 + y11) ** 2:
            out[i] = np.nan
            continue
        # Y⁻¹ = [[y11, -y01], [-y01, y00]] / det
        j00 = (x00 * y11 - x01 * y01) / det
        j01 = (x01 * y00 - x00 * y01) / det
        j10 = (x10 * y11 - x11 * y01) / det
        j11 = (x11 * y00 - x10 * y01) / det
        acc = 0.0
        for q in range(cnt):
            j = nb[q]
            a0, a1 = d0[q, 0], d0[q, 1]
            b0 = a0 + disp[j, 0] - disp[i, 0]
            b1 = a1 + disp[j, 1] - disp[i, 1]
            e0 = b0 - (j00 * a0 + j01 * a1)
            e1 = b1 - (j10 * a0 + j11 * a1)
            acc += e0 * e0 + e1 * e1
        out[i] = acc / cnt


def cells_per_side(box_length: float, target: float) -> int:
    """Cells per side of side ≈ target (at least 1 and at most 512)."""
    return int(min(512, max(1, math.floor(box_length / max(target, 1e-9)))))
