"""Numba kernel of the pair binning of the flow field (polar and Cartesian grids in one pass).

Arrays and accumulators as in `polyshear.analysis.kernels` (whose docstring states the
layouts and the Lees–Edwards cell traversal): ``pos``/``disp`` (N, 2) float64, classes
in CSR form, flat C-order accumulators ``polar`` (C, n_r, n_theta, 3) and ``xy``
(C_xy, n_xy, n_xy, 3).

Per reference disk a (in cell order) the work is split into three plain loops, so that
the expensive one runs over long arrays rather than over one row of cells at a time:

1. gather: the separations of every candidate k > a of every visited row of cells
   (copies only, one short loop per run of cells);
2. geometry (`polyshear.analysis.pair_geometry`), branch-free over all of a's candidates
   (SIMD): r bin (−1 outside 0 < r < r_max), the θ bin of both directions from a
   polynomial arctangent (flagged when within its ``ANGLE_GUARD`` of an edge), v·r̂ of
   both directions, sin 2θ and whether the pair is inside the Cartesian grid (its two
   cells too when there is no polar grid);
3. adds, over the accepted candidates only, the polar grid's and the Cartesian grids' in
   loops of their own; a flagged pair's θ bin is first settled by the exact test against
   the edge table, and the Cartesian cells of the pairs a grid takes are computed there.
   One loop over both kept too many arrays live for the registers; indices are unsigned
   (no negative-index wrap). The polar adds run layer by layer (`fields.polar_layers`: a
   layer gives a disk at most one class, and a class lives in one layer), so their loop
   over the pairs holds no loop over a disk's classes (docs/performance.md, "The adds in
   loops of their own", "Conversions the vector unit can do").

The order of the adds into every accumulator entry is the pair order of a row-by-row
traversal (a ascending, rows, images, k ascending), and every value is computed by the
same expressions, so the sums are those of a single pass over the pairs (the polar and the
Cartesian grids are separate arrays, so their loops' order between them does not matter).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from polyshear.analysis.kernels import SLACK, build_cells, floor_div, reach_columns, reach_rows
from polyshear.analysis.pair_geometry import angle_bin_exact, geometry, geometry_xy, near_edge_bin, xy_bins
from polyshear.errors import InputError

# candidates binned per flush: the buffers (~240 KB) stay in L2, and most disks need a
# single flush (docs/performance.md, "A larger buffer")
BUFFER = 2048


@numba.njit(cache=True, nogil=True, inline="always")
def _add3(acc, base, a, b):
    """acc[base : base + 3] += (1, a, b); unsigned indices skip the negative-index wrap."""
    u = np.uint64(base)
    acc[u] += 1.0
    acc[u + np.uint64(1)] += a
    acc[u + np.uint64(2)] += b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bin_one_frame(pos, disp, box_length, shift, class_ptr, class_idx, layers, relative, with_polar,
                  r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, edge_cos, edge_sin,
                  polar, xy):
    """Each unordered pair once (k after a in cell order), added for a → k and for k → a.

    The reverse separation −d has the same r and sin 2θ and the θ bin shifted by
    n_theta/2 (the edge table is antisymmetric, so this is exact); odd n_theta computes it
    apart. Classes: the polar adds take each disk's class of every layer as an offset
    (``layers``, −1: none); the Cartesian ones take the first class of every disk as an
    offset and loop over the CSR list for further ones (a disk in a named range and a
    radius bin).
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
    s_layers = np.empty((layers.shape[0], n), dtype=np.int64)
    one_xy = np.full(n, -1, dtype=np.int64)  # the Cartesian offset of a disk with one class, which has a grid
    n_q = class_idx.shape[0]
    q_xy = np.empty(n_q, dtype=np.int64)
    for q in range(n_q):
        q_xy[q] = class_idx[q] * (n_xy * n_xy * 3) if class_idx[q] < n_xy_classes else -1
    # cell-ordered copies, x and y apart: a row of cells is one contiguous run of particles
    for k in range(n):
        o = order[k]
        sx[k], sy[k] = pos[o, 0], pos[o, 1]
        svx[k], svy[k] = disp[o, 0], disp[o, 1]
        sc0[k], sc1[k] = class_ptr[o], class_ptr[o + 1]
        for layer in range(layers.shape[0]):
            s_layers[layer, k] = layers[layer, o]
        if class_ptr[o + 1] > class_ptr[o]:
            # class_idx is sorted per disk: its first class says whether it has a Cartesian grid
            sxy[k] = class_idx[class_ptr[o]] < n_xy_classes
            if class_ptr[o + 1] - class_ptr[o] == 1:
                one_xy[k] = q_xy[class_ptr[o]]
    cap = BUFFER
    g_dx = np.empty(cap)
    g_dy = np.empty(cap)
    g_k = np.empty(cap, dtype=np.int64)
    g = np.empty((7, cap), dtype=np.int64)  # bins, offsets, kept candidates, near-edge flags
    gv = np.empty((5, cap))  # v·r̂ both ways, sin 2θ, the candidate's displacement
    g_vx, g_vy = gv[3], gv[4]
    cs = box_length / nc
    inv_nc = 1.0 / nc
    rmax2 = r_max * r_max
    inv_dr = n_r / r_max
    inv_dth = n_theta / (2.0 * math.pi)
    inv_dxy = n_xy / (2.0 * xy_extent)
    par = np.array([rmax2, inv_dr, inv_dth, xy_extent, inv_dxy, n_r, n_xy])
    # only the cells that can hold a pair, in the same order as a wider scan, so the adds
    # and their order are those of that scan
    slack = SLACK * box_length
    for a in range(n):
        xi, yi = sx[a], sy[a]
        row_lo, row_hi = reach_rows(yi, r_max, cs, slack)
        cnt = 0
        for ry_u in range(row_lo, row_hi + 1):
            cross = floor_div(ry_u, inv_nc)  # image count in y of this row
            ry = ry_u - cross * nc
            if start[(ry + 1) * nc] <= a + 1:  # the whole row comes before a in cell order: no k > a
                continue
            # a span wider than the box visits some disks twice, as two images: with
            # r_max <= L/2 at most one of them lies within r_max (cutting the span to one
            # box width dropped pairs near |dx| = r_max when r_max was close to L/2)
            col_lo, col_hi = reach_columns(ry_u, xi - cross * shift, yi, r_max, cs, slack)
            if col_hi < col_lo:
                continue
            oy = cross * box_length - yi
            for m in range(floor_div(col_lo, inv_nc), floor_div(col_hi, inv_nc) + 1):
                rx_a = max(col_lo - m * nc, 0)
                rx_b = min(col_hi - m * nc, nc - 1)
                ox = m * box_length + cross * shift - xi
                k0 = max(start[ry * nc + rx_a], a + 1)
                k1 = start[ry * nc + rx_b + 1]
                while k0 < k1:  # copied in pieces that fit; a full buffer is binned, in order
                    take = min(k1 - k0, cap - cnt)
                    for c in range(take):
                        k = np.uint64(k0 + c)
                        slot = np.uint64(cnt + c)
                        g_dx[slot] = sx[k] + ox
                        g_dy[slot] = sy[k] + oy
                        g_k[slot] = k0 + c
                    if with_polar:  # only the polar geometry reads the displacements from the buffer
                        for c in range(take):
                            g_vx[np.uint64(cnt + c)] = svx[np.uint64(k0 + c)]
                            g_vy[np.uint64(cnt + c)] = svy[np.uint64(k0 + c)]
                    cnt += take
                    k0 += take
                    if cnt == cap:
                        _flush(a, cnt, g_dx, g_dy, g_k, g, gv, svx, svy, sc0, sc1, sxy, one_xy, s_layers,
                               q_xy, relative, with_polar, n_theta, edge_cos, edge_sin, polar, xy, par)
                        cnt = 0
        _flush(a, cnt, g_dx, g_dy, g_k, g, gv, svx, svy, sc0, sc1, sxy, one_xy, s_layers,
               q_xy, relative, with_polar, n_theta, edge_cos, edge_sin, polar, xy, par)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _flush(a, cnt, g_dx, g_dy, g_k, g, gv, svx, svy, sc0, sc1, sxy, one_xy, s_layers, q_xy,
           relative, with_polar, n_theta, edge_cos, edge_sin, polar, xy, par):
    """Loops 2 and 3 of the module docstring over the ``cnt`` buffered candidates of disk a."""
    g_ir, g_pf, g_pb, g_cf, g_cb, keep, g_near = g[0], g[1], g[2], g[3], g[4], g[5], g[6]
    g_vf, g_vb, g_s2 = gv[0], gv[1], gv[2]
    rmax2, inv_dr, inv_dth, xy_extent, inv_dxy = par[0], par[1], par[2], par[3], par[4]
    n_r, n_xy = int(par[5]), int(par[6])
    vxi, vyi = svx[a], svy[a]
    if with_polar:
        geometry(cnt, g_dx, g_dy, gv[3], gv[4], vxi, vyi, relative, rmax2, inv_dr, n_r, inv_dth, n_theta,
                  xy_extent, inv_dxy, n_xy, g_ir, g_pf, g_pb, g_vf, g_vb, g_s2, g_cf, g_cb, g_near)
    else:
        geometry_xy(cnt, g_dx, g_dy, rmax2, xy_extent, inv_dxy, n_xy, g_ir, g_cf, g_cb)
    n_keep = 0
    for c in range(cnt):
        keep[n_keep] = c
        n_keep += np.int64(g_ir[c] >= 0)
    # the polar and the Cartesian adds in loops of their own (each accumulator still gets its
    # terms in pair order): one loop over both kept too many arrays live for the registers
    if with_polar:
        # few pairs are flagged, so most buffers have none: a vector sum of the flags is cheaper
        # than the pass's test of every kept pair (docs/performance.md, "The near-edge pass skipped
        # where nothing is flagged")
        flagged = 0
        for c in range(cnt):
            flagged += g_near[c]
        _polar_adds(n_keep, keep, flagged > 0, g_k, g_ir, g_pf, g_pb, g_near, g_dx, g_dy, g_vf, g_vb, g_s2, a,
                    s_layers, n_theta, inv_dth, edge_cos, edge_sin, polar)
    _xy_adds(n_keep, keep, g_k, g_cf, g_cb, g_dx, g_dy, with_polar, xy_extent, inv_dxy, n_xy, svx, svy, vxi, vyi,
             relative, sxy[a], one_xy[a], sc0[a], sc1[a], sxy, one_xy, sc0, sc1, q_xy, xy)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _polar_adds(n_keep, keep, flagged, g_k, g_ir, g_pf, g_pb, g_near, g_dx, g_dy, g_vf, g_vb, g_s2, a,
                s_layers, n_theta, inv_dth, edge_cos, edge_sin, polar):
    """The polar grid's adds of the kept candidates, layer by layer: a → k then k → a, pair
    by pair (unsigned indices: no negative-index wrap to compute).

    A class lives in one layer and a disk has at most one class per layer
    (`fields.polar_layers`), so every accumulator entry still gets its terms in pair order,
    and the loop over the pairs holds no loop over classes. The θ bins the polynomial
    angle left open are settled first, in place, when the buffer has any (``flagged``)."""
    half = n_theta // 2
    even = n_theta % 2 == 0
    for h in range(n_keep if flagged or not even else 0):
        c = np.uint64(keep[h])
        if g_near[c]:  # within the guard of an edge: the exact test
            it = near_edge_bin(g_dx[c], g_dy[c], inv_dth, n_theta, edge_cos, edge_sin)
            g_pf[c] = (g_ir[c] * n_theta + it) * 3
            g_pb[c] = (g_ir[c] * n_theta + (it + half if it < half else it - half)) * 3
        if not even:
            g_pb[c] = (g_ir[c] * n_theta + angle_bin_exact(-g_dx[c], -g_dy[c], n_theta, edge_cos, edge_sin)) * 3
    for layer in range(s_layers.shape[0]):
        offset = s_layers[layer]
        a_offset = offset[a]
        if a_offset >= 0:  # two loops, not a test inside one: LLVM left that test in the loop
            for h in range(n_keep):
                c = np.uint64(keep[h])
                s2 = g_s2[c]
                _add3(polar, a_offset + g_pf[c], g_vf[c], s2)
                b_offset = offset[np.uint64(g_k[c])]
                if b_offset >= 0:
                    _add3(polar, b_offset + g_pb[c], g_vb[c], s2)
        else:
            for h in range(n_keep):
                c = np.uint64(keep[h])
                b_offset = offset[np.uint64(g_k[c])]
                if b_offset >= 0:
                    _add3(polar, b_offset + g_pb[c], g_vb[c], g_s2[c])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _xy_adds(n_keep, keep, g_k, g_cf, g_cb, g_dx, g_dy, bins_here, xy_extent, inv_dxy, n_xy, svx, svy, vxi, vyi,
             relative, a_xy, a_one, a0, a1, sxy, one_xy, sc0, sc1, q_xy, xy):
    """The Cartesian grids' adds of the kept candidates: a → k then k → a, pair by pair.

    ``bins_here``: the geometry left only the in-grid flag, and the bins are computed
    here for the pairs a grid takes (few of them, when only named classes have grids)."""
    for h in range(n_keep):
        c = np.uint64(keep[h])
        cell = g_cf[c]
        if cell < 0:
            continue
        k = np.uint64(g_k[c])
        if not (a_xy or sxy[k]):
            continue
        if bins_here:
            cell, back = xy_bins(g_dx[c], g_dy[c], xy_extent, inv_dxy, n_xy)
        else:
            back = g_cb[c]
        if a_xy:  # a is the reference, k the neighbour at +d
            vx = svx[k] - vxi if relative else svx[k]
            vy = svy[k] - vyi if relative else svy[k]
            if a_one >= 0:  # one class (the common case): no loop
                _add3(xy, a_one + cell, vx, vy)
            else:
                for q in range(a0, a1):
                    o = q_xy[np.uint64(q)]
                    if o >= 0:
                        _add3(xy, o + cell, vx, vy)
        if sxy[k]:  # k is the reference, a the neighbour at −d
            vx = vxi - svx[k] if relative else vxi
            vy = vyi - svy[k] if relative else vyi
            b_one = one_xy[k]
            if b_one >= 0:
                _add3(xy, b_one + back, vx, vy)
            else:
                for q in range(sc0[k], sc1[k]):
                    o = q_xy[np.uint64(q)]
                    if o >= 0:
                        _add3(xy, o + back, vx, vy)


@numba.njit(cache=True, nogil=True)
def bin_pairs_frames(pos, disp, box_length, shifts, class_ptr, class_idx, layers, relative, with_polar,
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
        bin_one_frame(pos[w], disp[w], box_length, shifts[w], class_ptr, class_idx, layers, relative, with_polar,
                      r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, edge_cos, edge_sin,
                      polar, xy)
