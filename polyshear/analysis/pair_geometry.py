"""Numba kernels of the pair binning's geometry: the bins of a buffer of separations.

Loop 2 of `polyshear.analysis.binning` (whose docstring states the buffers and the order
of the adds), and the exact θ bin of a pair near an edge. The θ bin comes from a
polynomial arctangent, flagged when within ``ANGLE_GUARD`` of an edge so that the adds
settle it by the exact test against the edge table (which side of the edge d lies on).
"""

from __future__ import annotations

import math

import numba
import numpy as np

ANGLE_GUARD = 4e-5  # rad: 4x the polynomial arctangent's error bound


@numba.njit(cache=True, nogil=True, error_model="numpy")
def geometry(cnt, g_dx, g_dy, g_vx, g_vy, vxi, vyi, relative, rmax2, inv_dr, n_r, inv_dth, n_theta,
             xy_extent, inv_dxy, n_xy, g_ir, g_pf, g_pb, g_vf, g_vb, g_s2, g_cf, g_cb, g_near):
    """Loop 2 of `polyshear.analysis.binning` over the first ``cnt`` candidates (no branches, no gathers).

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
def geometry_xy(cnt, g_dx, g_dy, rmax2, xy_extent, inv_dxy, n_xy, g_ir, g_cf, g_cb):
    """Loop 2 for the Cartesian grid alone: no r, no angle (g_ir is 0 for a pair, −1 if none)."""
    for g in range(cnt):
        dx = g_dx[g]
        dy = g_dy[g]
        r2 = dx * dx + dy * dy
        ok = (r2 < rmax2) & (r2 > 0.0)
        in_xy = (abs(dx) < xy_extent) & (abs(dy) < xy_extent)
        cell, back = xy_bins(dx, dy, xy_extent, inv_dxy, n_xy)
        g_ir[g] = 0 if ok else -1
        g_cf[g] = cell if in_xy else -1
        g_cb[g] = back


@numba.njit(cache=True, nogil=True, inline="always")
def xy_bins(dx, dy, xy_extent, inv_dxy, n_xy):
    """Offsets (+d, −d) of a separation's Cartesian cells, computed as floats (whole and
    exact here) and converted through int32, as the polar offsets in `geometry`."""
    top = n_xy - 1.0
    ix = np.floor(min(max((dx + xy_extent) * inv_dxy, 0.0), top))
    iy = np.floor(min(max((dy + xy_extent) * inv_dxy, 0.0), top))
    jx = np.floor(min(max((xy_extent - dx) * inv_dxy, 0.0), top))
    jy = np.floor(min(max((xy_extent - dy) * inv_dxy, 0.0), top))
    return np.int64(np.int32((ix * n_xy + iy) * 3.0)), np.int64(np.int32((jx * n_xy + jy) * 3.0))


@numba.njit(cache=True, nogil=True)
def near_edge_bin(dx, dy, inv_dth, n_theta, edge_cos, edge_sin):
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
def angle_bin_exact(dx, dy, n_theta, edge_cos, edge_sin):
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
