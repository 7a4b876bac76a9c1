"""The step loop's small per-disk kernels: the move with its checks, the rebuild bound's
maximum, the positions copied back from x/y rows.

Arrays: xy and xy_next (2, N) float64 (x and y rows), w (N, 2) float64, squares (N,).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def store_rows(xy, positions):
    for i in range(positions.shape[0]):
        positions[i, 0] = xy[0, i]
        positions[i, 1] = xy[1, i]


@numba.njit(cache=True, error_model="numpy")
def largest(squares, scratch):
    """max of ``squares`` (N,) (finite, >= 0), for the rebuild bound: the largest bit
    pattern read as int64, which orders non-negative doubles as their values do, because an
    integer maximum vectorises and a float one does not (docs/performance.md, "Step cost").
    ``scratch`` (1,) int64."""
    bits = squares.view(np.int64)
    best = 0
    for i in range(bits.shape[0]):
        best = max(best, bits[i])
    scratch[0] = best
    return scratch.view(np.float64)[0]


@numba.njit(cache=True, error_model="numpy")
def move_checked(xy, xy_next, w, dt, rate, box_length, limit2, squares):
    """xy_next = xy + dt (u(y) + w) on x, y rows, |w_i|² into ``squares`` (N,); returns
    (whether a disk left [0, L)², status): status 0 if every |w_i|² <= limit2, else 1 (some
    w non-finite) or 2 (too fast), and then xy_next is to be ignored.

    One pass over flat views, with the check (a count, no running maximum): cheaper than
    the three passes it replaced (docs/performance.md, "Step cost").
    """
    n = xy.shape[1]
    flat_w = w.reshape(2 * n)
    x = xy[0]
    y = xy[1]
    x_next = xy_next[0]
    y_next = xy_next[1]
    outside = 0
    bad = 0
    for i in range(n):
        wx = flat_w[2 * i]
        wy = flat_w[2 * i + 1]
        square = wx * wx + wy * wy
        squares[i] = square
        bad += not square <= limit2  # NaN counts
        new_x = x[i] + dt * (rate * y[i] + wx)
        new_y = y[i] + dt * wy
        outside += (new_x < 0.0) | (new_x >= box_length) | (new_y < 0.0) | (new_y >= box_length)
        x_next[i] = new_x
        y_next[i] = new_y
    if bad:
        for k in range(2 * n):
            if not math.isfinite(flat_w[k]):
                return False, 1
        return False, 2
    return outside > 0, 0
