"""Numba kernel of the pair binning of the flow field (polar and Cartesian grids in one pass).

Arrays and accumulators as in `polyshear.analysis.kernels` (whose docstring states the
layouts and the Lees–Edwards cell traversal): ``pos``/``disp`` (N, 2) float64, classes
in CSR form, flat C-order accumulators ``polar`` (C, n_r, n_theta, 3) and ``xy``
(C_xy, n_xy, n_xy, 3).

Per reference disk a (in cell order) the work is split into three plain loops, so that
the expensive one runs over long arrays rather than over one row of cells at a time:

1. gather: the separations of every candidate k > a of every visited row of cells
   (copies only, one short loop per run of cells);
2. geometry, branch-free over all of a's candidates (SIMD): r bin (−1 outside
   0 < r < r_max), the θ bin of both directions from a polynomial arctangent (flagged
   when within ``ANGLE_GUARD`` of an edge), v·r̂ of both directions, sin 2θ and whether
   the pair is inside the Cartesian grid (its two cells too when there is no polar grid);
3. adds, over the accepted candidates only, the polar grid's and the Cartesian grids' in
   loops of their own; a flagged pair's θ bin is first settled by the exact test against
   the edge table (which side of the edge d lies on), and the Cartesian cells of the pairs
   a grid takes are computed there. One loop over both kept too many
   arrays live for the registers; indices are unsigned (no negative-index wrap) and a disk
   of one class skips its class loop (docs/performance.md, "The adds in loops of their own").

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
from polyshear.errors import InputError

BUFFER = 512  # candidates binned per flush: the buffers (~60 KB) stay in cache
ANGLE_GUARD = 4e-5  # rad: 4x the polynomial arctangent's error bound


@numba.njit(cache=True, nogil=True, inline="always")
def _add3(acc, base, a, b):
    """acc[base : base + 3] += (1, a, b); unsigned indices skip the negative-index wrap."""
    u = np.uint64(base)
    acc[u] += 1.0
    acc[u + np.uint64(1)] += a
    acc[u + np.uint64(2)] += b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _geometry(cnt, g_dx, g_dy, g_vx, g_vy, vxi, vyi, relative, rmax2, inv_dr, n_r, inv_dth, n_theta,
              xy_extent, inv_dxy, n_xy, g_ir, g_pf, g_pb, g_vf, g_vb, g_s2, g_cf, g_cb, g_near):
    """Loop 2 of the module docstring over the first ``cnt`` candidates (no branches, no gathers).

    The θ bin is floor of the polynomial angle's bin coordinate; within ``ANGLE_GUARD`` of
    an edge (``g_near``) the adds settle it exactly against the edge table instead.
    """
    half_turn = n_theta // 2
    guard = ANGLE_GUARD * inv_dth
    for g in range(cnt):
        dx = g_dx[g]
        dy = g_dy[g]
        r2 = dx * dx + dy * dy
        ok = (r2 < rmax2) & (r2 > 0.0)  # r2 == 0: coincident disks (direction undefined)
        r2 = r2 if ok else 1.0  # keeps the rejected lanes finite
        r = math.sqrt(r2)
        inv_r = 1.0 / r
        ax, ay = abs(dx), abs(dy)
        # a float32 quotient is far inside the guard and divides twice as fast
        t = np.float64(np.float32(min(ax, ay)) / np.float32(max(max(ax, ay), 1e-30)))
        t2 = t * t
        ang = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))))
        ang = 0.5 * math.pi - ang if ay > ax else ang
        ang = math.pi - ang if dx < 0.0 else ang
        ang = -ang if dy < 0.0 else ang
        x = (ang + math.pi) * inv_dth
        # bins and offsets as floats (whole and exact here; x >= 0, so flooring is truncating),
        # converted once through int32: AVX2 converts four doubles to int32 at once, not to
        # int64, and has no int64 multiply (FieldGrid.check keeps the offsets below 2**31;
        # docs/performance.md, "Conversions the vector unit can do")
        xf = np.floor(x)
        it = min(max(xf, 0.0), n_theta - 1.0)
        frac = x - xf
        g_near[g] = np.int64((frac < guard) | (frac > 1.0 - guard))
        it_back = it + half_turn if it < half_turn else it - half_turn
        ir = np.floor(min(r * inv_dr, n_r - 1.0))
        g_ir[g] = np.int64(np.int32(ir)) if ok else -1
        g_pf[g] = np.int64(np.int32((ir * n_theta + it) * 3.0))
        g_pb[g] = np.int64(np.int32((ir * n_theta + it_back) * 3.0))
        ux = dx * inv_r
        uy = dy * inv_r
        g_s2[g] = 2.0 * ux * uy
        vxj, vyj = g_vx[g], g_vy[g]
        vx = vxj - vxi if relative else vxj
        vy = vyj - vyi if relative else vyj
        g_vf[g] = vx * ux + vy * uy
        vx = vxi - vxj if relative else vxi
        vy = vyi - vyj if relative else vyi
        g_vb[g] = -(vx * ux + vy * uy)
        in_xy = (ax < xy_extent) & (ay < xy_extent)
        g_cf[g] = 0 if in_xy else -1  # the bins follow in the adds, for the pairs a grid takes


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _geometry_xy(cnt, g_dx, g_dy, rmax2, xy_extent, inv_dxy, n_xy, g_ir, g_cf, g_cb):
    """Loop 2 for the Cartesian grid alone: no r, no angle (g_ir is 0 for a pair, −1 if none)."""
    for g in range(cnt):
        dx = g_dx[g]
        dy = g_dy[g]
        r2 = dx * dx + dy * dy
        ok = (r2 < rmax2) & (r2 > 0.0)
        in_xy = (abs(dx) < xy_extent) & (abs(dy) < xy_extent)
        cell, back = _xy_bins(dx, dy, xy_extent, inv_dxy, n_xy)
        g_ir[g] = 0 if ok else -1
        g_cf[g] = cell if in_xy else -1
        g_cb[g] = back


@numba.njit(cache=True, nogil=True, inline="always")
def _xy_bins(dx, dy, xy_extent, inv_dxy, n_xy):
    """Offsets (+d, −d) of a separation's Cartesian cells, computed as floats (whole and
    exact here) and converted through int32, as the polar offsets in `_geometry`."""
    top = n_xy - 1.0
    ix = np.floor(min(max((dx + xy_extent) * inv_dxy, 0.0), top))
    iy = np.floor(min(max((dy + xy_extent) * inv_dxy, 0.0), top))
    jx = np.floor(min(max((xy_extent - dx) * inv_dxy, 0.0), top))
    jy = np.floor(min(max((xy_extent - dy) * inv_dxy, 0.0), top))
    return np.int64(np.int32((ix * n_xy + iy) * 3.0)), np.int64(np.int32((jx * n_xy + jy) * 3.0))


@numba.njit(cache=True, nogil=True)
def _near_edge_bin(dx, dy, inv_dth, n_theta, edge_cos, edge_sin):
    """θ bin of (dx, dy): the edge e nearest the polynomial angle, then the side of e that d is on."""
    ax, ay = abs(dx), abs(dy)
    t = min(ax, ay) / max(max(ax, ay), 1e-300)
    t2 = t * t
    ang = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))))
    ang = 0.5 * math.pi - ang if ay > ax else ang
    ang = math.pi - ang if dx < 0.0 else ang
    ang = -ang if dy < 0.0 else ang
    e = min(max(int((ang + math.pi) * inv_dth + 0.5), 0), n_theta)
    it = e - np.int64(edge_cos[e + 1] * dy - edge_sin[e + 1] * dx < 0.0)
    return min(max(it, 0), n_theta - 1)


@numba.njit(cache=True, nogil=True)
def _angle_bin_exact(dx, dy, n_theta, edge_cos, edge_sin):
    """θ bin of (dx, dy) by the polynomial guess and both neighbouring edges (odd n_theta)."""
    ax, ay = abs(dx), abs(dy)
    t = min(ax, ay) / max(ax, ay)
    t2 = t * t
    a = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))))
    a = 0.5 * math.pi - a if ay > ax else a
    a = math.pi - a if dx < 0.0 else a
    a = -a if dy < 0.0 else a
    k = int((a + math.pi) * (n_theta / (2.0 * math.pi)))
    k = min(max(k, 0), n_theta - 1)
    below = edge_cos[k + 1] * dy - edge_sin[k + 1] * dx < 0.0
    above = edge_cos[k + 2] * dy - edge_sin[k + 2] * dx >= 0.0
    k = k - np.int64(below) + np.int64(above)
    return min(max(k, 0), n_theta - 1)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bin_one_frame(pos, disp, box_length, shift, class_ptr, class_idx, relative, with_polar,
                  r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, edge_cos, edge_sin,
                  polar, xy):
    """Each unordered pair once (k after a in cell order), added for a → k and for k → a.

    The reverse separation −d has the same r and sin 2θ and the θ bin shifted by
    n_theta/2 (the edge table is antisymmetric, so this is exact); odd n_theta computes it
    apart. Classes: the first class of every disk is precomputed as an offset (−1: none),
    further ones (a disk in a named range and a radius bin) loop over the CSR list.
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
    first_polar = np.full(n, -1, dtype=np.int64)
    one_xy = np.full(n, -1, dtype=np.int64)  # the Cartesian offset of a disk with one class, which has a grid
    n_q = class_idx.shape[0]
    q_polar = np.empty(n_q, dtype=np.int64)
    q_xy = np.empty(n_q, dtype=np.int64)
    for q in range(n_q):
        q_polar[q] = class_idx[q] * (n_r * n_theta * 3)
        q_xy[q] = class_idx[q] * (n_xy * n_xy * 3) if class_idx[q] < n_xy_classes else -1
    # cell-ordered copies, x and y apart: a row of cells is one contiguous run of particles
    for k in range(n):
        o = order[k]
        sx[k], sy[k] = pos[o, 0], pos[o, 1]
        svx[k], svy[k] = disp[o, 0], disp[o, 1]
        sc0[k], sc1[k] = class_ptr[o], class_ptr[o + 1]
        if class_ptr[o + 1] > class_ptr[o]:
            first_polar[k] = q_polar[class_ptr[o]]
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
                        _flush(a, cnt, g_dx, g_dy, g_k, g, gv, svx, svy, sc0, sc1, sxy, one_xy, first_polar, q_polar,
                               q_xy, relative, with_polar, n_theta, edge_cos, edge_sin, polar, xy, par)
                        cnt = 0
        _flush(a, cnt, g_dx, g_dy, g_k, g, gv, svx, svy, sc0, sc1, sxy, one_xy, first_polar, q_polar,
               q_xy, relative, with_polar, n_theta, edge_cos, edge_sin, polar, xy, par)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _flush(a, cnt, g_dx, g_dy, g_k, g, gv, svx, svy, sc0, sc1, sxy, one_xy, first_polar, q_polar, q_xy,
           relative, with_polar, n_theta, edge_cos, edge_sin, polar, xy, par):
    """Loops 2 and 3 of the module docstring over the ``cnt`` buffered candidates of disk a."""
    g_ir, g_pf, g_pb, g_cf, g_cb, keep, g_near = g[0], g[1], g[2], g[3], g[4], g[5], g[6]
    g_vf, g_vb, g_s2 = gv[0], gv[1], gv[2]
    rmax2, inv_dr, inv_dth, xy_extent, inv_dxy = par[0], par[1], par[2], par[3], par[4]
    n_r, n_xy = int(par[5]), int(par[6])
    vxi, vyi = svx[a], svy[a]
    if with_polar:
        _geometry(cnt, g_dx, g_dy, gv[3], gv[4], vxi, vyi, relative, rmax2, inv_dr, n_r, inv_dth, n_theta,
                  xy_extent, inv_dxy, n_xy, g_ir, g_pf, g_pb, g_vf, g_vb, g_s2, g_cf, g_cb, g_near)
    else:
        _geometry_xy(cnt, g_dx, g_dy, rmax2, xy_extent, inv_dxy, n_xy, g_ir, g_cf, g_cb)
    n_keep = 0
    for c in range(cnt):
        keep[n_keep] = c
        n_keep += np.int64(g_ir[c] >= 0)
    # the polar and the Cartesian adds in loops of their own (each accumulator still gets its
    # terms in pair order): one loop over both kept too many arrays live for the registers
    if with_polar:
        _polar_adds(n_keep, keep, g_k, g_ir, g_pf, g_pb, g_near, g_dx, g_dy, g_vf, g_vb, g_s2, first_polar[a],
                    sc0[a], sc1[a], first_polar, sc0, sc1, q_polar, n_theta, inv_dth, edge_cos, edge_sin, polar)
    _xy_adds(n_keep, keep, g_k, g_cf, g_cb, g_dx, g_dy, with_polar, xy_extent, inv_dxy, n_xy, svx, svy, vxi, vyi,
             relative, sxy[a], one_xy[a], sc0[a], sc1[a], sxy, one_xy, sc0, sc1, q_xy, xy)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _polar_adds(n_keep, keep, g_k, g_ir, g_pf, g_pb, g_near, g_dx, g_dy, g_vf, g_vb, g_s2, a_first, a0, a1,
                first_polar, sc0, sc1, q_polar, n_theta, inv_dth, edge_cos, edge_sin, polar):
    """The polar grid's adds of the kept candidates: a → k then k → a, pair by pair
    (unsigned indices: no negative-index wrap to compute)."""
    half = n_theta // 2
    even = n_theta % 2 == 0
    for h in range(n_keep):
        c = np.uint64(keep[h])
        pf = g_pf[c]
        pb = g_pb[c]
        if g_near[c]:  # within the guard of an edge: the exact test
            it = _near_edge_bin(g_dx[c], g_dy[c], inv_dth, n_theta, edge_cos, edge_sin)
            pf = (g_ir[c] * n_theta + it) * 3
            pb = (g_ir[c] * n_theta + (it + half if it < half else it - half)) * 3
        if not even:
            pb = (g_ir[c] * n_theta + _angle_bin_exact(-g_dx[c], -g_dy[c], n_theta, edge_cos, edge_sin)) * 3
        s2 = g_s2[c]
        if a_first >= 0:
            v = g_vf[c]
            _add3(polar, a_first + pf, v, s2)
            for q in range(a0 + 1, a1):
                _add3(polar, q_polar[np.uint64(q)] + pf, v, s2)
        k = np.uint64(g_k[c])
        b_first = first_polar[k]
        if b_first >= 0:
            v = g_vb[c]
            _add3(polar, b_first + pb, v, s2)
            for q in range(sc0[k] + 1, sc1[k]):
                _add3(polar, q_polar[np.uint64(q)] + pb, v, s2)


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
            cell, back = _xy_bins(g_dx[c], g_dy[c], xy_extent, inv_dxy, n_xy)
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
        bin_one_frame(pos[w], disp[w], box_length, shifts[w], class_ptr, class_idx, relative, with_polar,
                      r_max, n_r, n_theta, xy_extent, n_xy, n_xy_classes, nc, edge_cos, edge_sin,
                      polar, xy)
