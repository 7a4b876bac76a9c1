"""Numba kernels: Lees–Edwards cell lists, fused pair binning of the flow field, D²_min.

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
pair is counted twice. One extra cell of margin on every side guards the cell
assignment against rounding.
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
def _angle_bin(dx, dy, inv_dth, n_theta, edge_cos, edge_sin):
    """Bin k of θ = atan2(dy, dx) among edges θ_k = −π + k·2π/n_theta, without atan2
    (one pair at a time: the reverse direction at odd n_theta).

    A polynomial arctangent (error < 1e-5 rad, below any bin width allowed) gives a
    guess; one cross-product test against each neighbouring edge makes the bin exact.
    Selects rather than branches (pair directions are random, branches would
    mispredict), and computed from (dx, dy) so that it does not wait for the sqrt.
    ``edge_cos/sin`` are padded by one edge on each side (index k + 1 is edge k).
    """
    ax, ay = abs(dx), abs(dy)
    t = min(ax, ay) / max(ax, ay)
    t2 = t * t
    a = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))))
    a = 0.5 * math.pi - a if ay > ax else a
    a = math.pi - a if dx < 0.0 else a
    a = -a if dy < 0.0 else a
    k = int((a + math.pi) * inv_dth)
    k = min(max(k, 0), n_theta - 1)
    below = edge_cos[k + 1] * dy - edge_sin[k + 1] * dx < 0.0
    above = edge_cos[k + 2] * dy - edge_sin[k + 2] * dx >= 0.0
    k = k - np.int64(below) + np.int64(above)
    return min(max(k, 0), n_theta - 1)


@numba.njit(cache=True, nogil=True, inline="always")
def _add3(acc, base, a, b):
    """acc[base : base + 3] += (1, a, b); unsigned indices skip the negative-index wrap."""
    u = np.uint64(base)
    acc[u] += 1.0
    acc[u + np.uint64(1)] += a
    acc[u + np.uint64(2)] += b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _bin_one_frame(pos, disp, box_length, shift, class_ptr, class_idx, relative, with_polar,
                   r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, edge_cos, edge_sin,
                   polar, xy):
    """Each unordered pair once (j after i in cell order), added for i → j and for j → i.

    For every run of cells in a row, one branch-free loop (which the compiler turns into
    SIMD; ``error_model="numpy"`` keeps division checks out of it) computes the geometry
    of every candidate: separation, unit vector, r bin (−1 outside 0 < r < r_max), the
    nearest angle edge from a polynomial arctangent (error < 1e-5 rad, far below half a
    bin), both Cartesian bins. A second loop settles the angle bin exactly with one
    cross-product test against that edge and does the adds.

    The reverse separation −d has the same r and sin 2θ and the angle bin shifted by
    n_theta/2 (the edge table is antisymmetric, so this is exact); odd n_theta computes it.
    ``polar`` and ``xy`` are the flat (C-order) accumulators; every class's block starts at
    a precomputed offset, so a pair's add is one index sum per class.
    """
    n = pos.shape[0]
    start, order = build_cells(pos, box_length, nc)
    sx = np.empty(n)
    sy = np.empty(n)
    svx = np.empty(n)
    svy = np.empty(n)
    sc0 = np.empty(n, dtype=np.int64)
    sc1 = np.empty(n, dtype=np.int64)
    sxy = np.zeros(n, dtype=np.bool_)
    # cell-ordered copies, x and y apart: a row of cells is one contiguous run of particles
    for k in range(n):
        o = order[k]
        sx[k], sy[k] = pos[o, 0], pos[o, 1]
        svx[k], svy[k] = disp[o, 0], disp[o, 1]
        sc0[k], sc1[k] = class_ptr[o], class_ptr[o + 1]
        # class_idx is sorted per disk: its first class says whether it has a Cartesian grid
        sxy[k] = class_ptr[o + 1] > class_ptr[o] and class_idx[class_ptr[o]] < n_xy_classes
    n_q = class_idx.shape[0]
    q_polar = np.empty(n_q, dtype=np.int64)
    q_xy = np.empty(n_q, dtype=np.int64)
    for q in range(n_q):
        q_polar[q] = class_idx[q] * (n_r * n_theta * 3)
        q_xy[q] = class_idx[q] * (n_xy * n_xy * 3) if class_idx[q] < n_xy_classes else -1
    # per-candidate geometry of one run of cells, computed in a branch-free (SIMD) pass
    g_dx = np.empty(n)
    g_dy = np.empty(n)
    g_ux = np.empty(n)
    g_uy = np.empty(n)
    g_ir = np.empty(n, dtype=np.int64)
    g_edge = np.empty(n, dtype=np.int64)
    g_fwd = np.empty(n, dtype=np.int64)
    g_back = np.empty(n, dtype=np.int64)
    cs = box_length / nc
    r_visit = r_max
    rv2 = rmax2 = r_max * r_max
    inv_dr = n_r / r_max
    inv_dth = n_theta / (2.0 * math.pi)
    inv_dxy = n_xy / (2.0 * xy_extent)
    half_turn = n_theta // 2
    even = n_theta % 2 == 0
    for a in range(n):
        a0, a1 = sc0[a], sc1[a]
        a_ref = a1 > a0
        a_xy = sxy[a]
        xi, yi = sx[a], sy[a]
        vxi, vyi = svx[a], svy[a]
        row_lo = int(math.floor((yi - r_visit) / cs)) - 1
        row_hi = int(math.floor((yi + r_visit) / cs)) + 1
        for ry_u in range(row_lo, row_hi + 1):
            cross = ry_u // nc  # image count in y of this row
            ry = ry_u - cross * nc
            # nearest |dy| between disk i and this row, to trim the x range to the circle
            band_lo = ry_u * cs - yi
            band_hi = band_lo + cs
            dymin = 0.0 if band_lo <= 0.0 <= band_hi else min(abs(band_lo), abs(band_hi))
            if dymin * dymin > rv2:
                continue
            half = math.sqrt(rv2 - dymin * dymin)
            xs = xi - cross * shift
            col_lo = int(math.floor((xs - half) / cs)) - 1
            col_hi = int(math.floor((xs + half) / cs)) + 1
            if col_hi - col_lo + 1 > nc:  # the whole row, once
                col_hi = col_lo + nc - 1
            oy = cross * box_length - yi
            for m in range(col_lo // nc, col_hi // nc + 1):
                rx_a = max(col_lo - m * nc, 0)
                rx_b = min(col_hi - m * nc, nc - 1)
                ox = m * box_length + cross * shift - xi
                k0 = max(start[ry * nc + rx_a], a + 1)
                k1 = start[ry * nc + rx_b + 1]
                for k in range(k0, k1):
                    dx = sx[k] + ox
                    dy = sy[k] + oy
                    r2 = dx * dx + dy * dy
                    ok = r2 < rmax2 and r2 > 0.0  # r2 == 0: coincident disks (direction undefined)
                    r2 = r2 if ok else 1.0  # keeps the rejected lanes finite
                    r = math.sqrt(r2)
                    inv_r = 1.0 / r
                    ax, ay = abs(dx), abs(dy)
                    t = min(ax, ay) / max(max(ax, ay), 1e-300)
                    t2 = t * t
                    ang = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))))
                    ang = 0.5 * math.pi - ang if ay > ax else ang
                    ang = math.pi - ang if dx < 0.0 else ang
                    ang = -ang if dy < 0.0 else ang
                    in_xy = ax < xy_extent and ay < xy_extent
                    ix = min(max(int((dx + xy_extent) * inv_dxy), 0), n_xy - 1)
                    iy = min(max(int((dy + xy_extent) * inv_dxy), 0), n_xy - 1)
                    jx = min(max(int((xy_extent - dx) * inv_dxy), 0), n_xy - 1)
                    jy = min(max(int((xy_extent - dy) * inv_dxy), 0), n_xy - 1)
                    g = k - k0
                    g_dx[g] = dx
                    g_dy[g] = dy
                    g_ux[g] = dx * inv_r
                    g_uy[g] = dy * inv_r
                    g_ir[g] = min(int(r * inv_dr), n_r - 1) if ok else -1
                    g_edge[g] = min(max(int((ang + math.pi) * inv_dth + 0.5), 0), n_theta)
                    g_fwd[g] = (ix * n_xy + iy) * 3 if in_xy else -1
                    g_back[g] = (jx * n_xy + jy) * 3
                for g in range(k1 - k0):
                    ir = g_ir[g]
                    if ir < 0:
                        continue
                    k = k0 + g
                    b0, b1 = sc0[k], sc1[k]
                    b_ref = b1 > b0
                    dx, dy, ux, uy = g_dx[g], g_dy[g], g_ux[g], g_uy[g]
                    s2 = 2.0 * ux * uy
                    vxj, vyj = svx[k], svy[k]
                    if with_polar:
                        e = g_edge[g]  # θ bin is e − 1 or e: which side of edge e is d on?
                        it = e - np.int64(edge_cos[e + 1] * dy - edge_sin[e + 1] * dx < 0.0)
                        it = min(max(it, 0), n_theta - 1)
                        if even:
                            it_back = it + half_turn if it < half_turn else it - half_turn
                        else:
                            it_back = _angle_bin(-dx, -dy, inv_dth, n_theta, edge_cos, edge_sin)
                        p_fwd = (ir * n_theta + it) * 3
                        p_back = (ir * n_theta + it_back) * 3
                    cell = g_fwd[g]
                    if a_ref:  # a is the reference, k the neighbour at +d
                        vx = vxj - vxi if relative else vxj
                        vy = vyj - vyi if relative else vyj
                        if with_polar:
                            vr = vx * ux + vy * uy
                            for q in range(a0, a1):
                                _add3(polar, q_polar[q] + p_fwd, vr, s2)
                        if a_xy and cell >= 0:
                            for q in range(a0, a1):
                                if q_xy[q] >= 0:
                                    _add3(xy, q_xy[q] + cell, vx, vy)
                    if b_ref:  # k is the reference, a the neighbour at −d
                        vx = vxi - vxj if relative else vxi
                        vy = vyi - vyj if relative else vyi
                        if with_polar:
                            vr = -(vx * ux + vy * uy)
                            for q in range(b0, b1):
                                _add3(polar, q_polar[q] + p_back, vr, s2)
                        if sxy[k] and cell >= 0:
                            back = g_back[g]
                            for q in range(b0, b1):
                                if q_xy[q] >= 0:
                                    _add3(xy, q_xy[q] + back, vx, vy)


@numba.njit(cache=True, nogil=True)
def bin_pairs_frames(pos, disp, box_length, shifts, class_ptr, class_idx, relative, with_polar,
                     r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, polar, xy):
    """Accumulate the pair binning of every window: pos, disp (W, N, 2), shifts (W,).

    ``with_polar`` False fills only the Cartesian grid (the polar sums stay untouched).

    polar, flat (C · n_r · n_theta · 3,), holds [count, Σ v·r̂, Σ sin 2θ] in C order of
    (C, n_r, n_theta, 3); xy, flat (C_xy · n_xy · n_xy · 3,), holds [count, Σ v_x, Σ v_y]
    in C order of (C_xy, n_xy, n_xy, 3) (counts as exact floats).
    """
    # edges padded by one on each side; edge k + n/2 is exactly minus edge k (even n)
    step = 2.0 * math.pi / n_theta
    edge_cos = np.empty(n_theta + 3)
    edge_sin = np.empty(n_theta + 3)
    for k in range(n_theta + 3):
        edge_cos[k] = math.cos(-math.pi + (k - 1) * step)
        edge_sin[k] = math.sin(-math.pi + (k - 1) * step)
    if n_theta % 2 == 0:
        h = n_theta // 2
        for k in range(h + 1, n_theta + 3):
            edge_cos[k] = -edge_cos[k - h]
            edge_sin[k] = -edge_sin[k - h]
    for w in range(pos.shape[0]):
        if not 0.0 <= shifts[w] < box_length:  # a NaN offset would make the cell ranges unbounded
            raise InputError("Lees-Edwards offsets must be finite and in [0, box_length)")
        _bin_one_frame(pos[w], disp[w], box_length, shifts[w], class_ptr, class_idx, relative, with_polar,
                       r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, edge_cos, edge_sin,
                       polar, xy)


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
    r_big = 0.0
    for i in range(n):
        if not 0.0 < radius[i] < box_length:
            raise InputError("radii must be finite and > 0")
        r_big = max(r_big, radius[i])
    cap = NEIGHBOUR_CAP
    nb = np.empty(cap, dtype=np.int64)
    d0 = np.empty((cap, 2))
    for i in range(n):
        xi, yi = pos[i, 0], pos[i, 1]
        rv = factor * (radius[i] + r_big)
        cnt = 0
        row_lo = int(math.floor((yi - rv) / cs)) - 1
        row_hi = int(math.floor((yi + rv) / cs)) + 1
        for ry_u in range(row_lo, row_hi + 1):
            cross = ry_u // nc
            ry = ry_u - cross * nc
            xs = xi - cross * shift
            col_lo = int(math.floor((xs - rv) / cs)) - 1
            col_hi = int(math.floor((xs + rv) / cs)) + 1
            for rx_u in range(col_lo, col_hi + 1):
                m = rx_u // nc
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
