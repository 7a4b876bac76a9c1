"""Verlet (pair) lists for wide size ratios under Lees–Edwards shear.

Method: a half Verlet list built from one uniform cell list, searched "large finds
small". Particles are ranked by radius; particle i looks for partners j of lower rank
(R_j <= R_i) only, within the square of half-width 2 R_i + skin around it, and keeps
the pair when its minimum-image distance is below R_i + R_j + skin. Cells are about a
mean diameter wide, so a small disk scans a handful of cells and each of the few
large disks scans a larger block: the work is Σ_i (2 R_i + skin)² ∝ N <R²>, O(N) at
any size ratio, and no pair is found twice. (A single cell list sized for the largest
pair would make every small disk scan ~(2 R_max)² / <R>² times too many candidates.)

Lees–Edwards: a cell row reached across the y boundary belongs to an image displaced
by n_y·s in x, so its search window is shifted by -n_y·s before the columns are
wrapped; the pair test itself takes the minimum image (`box.minimum_image_wrapped`), so a
window that is too wide can add nothing wrong. When the window would wrap onto itself (a box not much larger
than the search range) every cell is scanned instead, which stays correct.

Output (sorted, hence deterministic): CSR arrays ``row_start`` (N + 1,) int64 and
``partners`` (P,) uint32 (unsigned, so kernels index without wrap-around checks); the
partners j > i of particle i are ``partners[row_start[i]:row_start[i + 1]]``, increasing.
The box must be wider than twice the largest cutoff plus drift (`check_box`), else
`InputError` (e.g. N = 40 at α = 10).

Validity and rebuild rule (used by `polyshear.dynamics`): the list holds every pair
with d < R_i + R_j + skin at build time. Later, a pair's separation has changed by at
most Δγ·(2 R_max + 2 M) + 2 M, with Δγ the strain since the build (affine flow: at
most Δγ·|Δy| for a pair in contact) and M the largest nonaffine displacement of any
particle since the build. While that bound stays below the skin, every contact is in
the list.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from polyshear import box
from polyshear.errors import InputError

# in <R>. Measured (mean-field, N = 2500, alpha = 10): skin 0.2 / 0.35 / 0.5 / 0.8 give
# 6641 / 6915 / 7169 / 7695 listed pairs and 8.0 / 4.7 / 3.0 / 1.7 builds per 1000 steps
# (benchmarks/bench_simulate.py, table 6). With the build at ~0.4 ms, interleaved runs
# against skin 0.5 took 1.00-1.05x (0.3), 1.01x (0.4) and 1.01-1.02x (0.6) as long per step
# at dt 0.1 (harmonic) and 0.4 (durian)
DEFAULT_SKIN = 0.5
RUN = 8  # items of a window's run copied with a fixed trip count (a run holds ~1.5 per cell)


def check_box(radii: np.ndarray, box_length: float, skin: float) -> None:
    """Raise `InputError` unless the box is wide enough for a unique nearest image."""
    reach = 2.0 * float(np.max(radii)) + 2.0 * skin
    if not box_length > 2.0 * reach:
        raise InputError(
            f"box side {box_length:.3g} is too small for the largest disks (needs > {2 * reach:.3g},"
            f" 4 R_max + 4 skin): use a larger n"
        )


def size_rank(radii: np.ndarray) -> np.ndarray:
    """Rank of each particle by (radius, index): the order in which pairs are searched."""
    order = np.argsort(radii, kind="stable")
    rank = np.empty(len(radii), dtype=np.int64)
    rank[order] = np.arange(len(radii))
    return rank


def build(positions, radii, box_length, shift, skin=DEFAULT_SKIN):
    """Half Verlet list ``(row_start, partners)`` of all pairs with d < R_i + R_j + skin.

    ``positions`` (N, 2) wrapped into [0, L)², ``radii`` (N,), ``shift`` the reduced
    Lees–Edwards offset s.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 2 or positions.shape[0] != radii.shape[0]:
        raise InputError(f"positions must have shape (N, 2) with N = len(radii) (got {positions.shape})")
    check_box(radii, box_length, skin)
    return build_kernel(positions, radii, size_rank(radii), float(box_length), float(shift), float(skin))


@numba.njit(cache=True, nogil=True)
def counting_sort(cell_of, n_cells, order):
    """Particles sorted by cell, deterministically: ``order`` (at least N slots; the rest is
    left as it is) receives the particles of cell 0, then cell 1, ..., each in increasing
    index. Returns ``cell_start`` (n_cells + 1,) int64: cell c is
    ``order[cell_start[c]:cell_start[c + 1]]``. ``cell_of`` (N,) is computed by the caller
    with the arithmetic of its own search (here and in `polyshear.analysis.kernels`)."""
    n = cell_of.shape[0]
    cell_start = np.zeros(n_cells + 1, dtype=np.int64)
    for i in range(n):
        cell_start[cell_of[i] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(n):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    return cell_start


@numba.njit(cache=True, error_model="numpy")
def _keep_close(positions, radii, box_length, shift, skin, cand_i, cand_j, m, first, second, count):
    """Append the candidates q < m with d < R_i + R_j + skin to the pairs (min, max) from
    ``count`` on, growing the pair arrays if needed; returns (first, second, count)."""
    if count + m > first.shape[0]:
        capacity = 2 * (count + m)
        grown = np.empty(capacity, dtype=np.uint32)
        grown[:count] = first[:count]
        first = grown
        grown = np.empty(capacity, dtype=np.uint32)
        grown[:count] = second[:count]
        second = grown
    half = 0.5 * box_length
    inverse = 1.0 / box_length
    keep = np.empty(m, dtype=np.uint8)
    for q in range(m):  # no loop-carried dependence: vectorises
        i = cand_i[q]
        j = cand_j[q]
        dx, dy = box.minimum_image_wrapped(positions[i, 0] - positions[j, 0], positions[i, 1] - positions[j, 1],
                                           box_length, half, inverse, shift)
        cut = radii[i] + radii[j] + skin
        keep[q] = dx * dx + dy * dy < cut * cut
    for q in range(m):
        i = cand_i[q]
        j = cand_j[q]
        first[count] = min(i, j)
        second[count] = max(i, j)
        count += keep[q]
    return first, second, count


@numba.njit(cache=True, error_model="numpy")
def build_kernel(positions, radii, rank, box_length, shift, skin):
    """Numba body of `build` (``rank`` from `size_rank`); also called inside step loops."""
    n = positions.shape[0]
    ncell = max(1, int(box_length / (2.0 + skin)))
    cell = box_length / ncell
    # particles into cells (row-major)
    cell_of = np.empty(n, dtype=np.int32)
    for i in range(n):
        cx = min(int(positions[i, 0] / cell), ncell - 1)
        cy = min(int(positions[i, 1] / cell), ncell - 1)
        cell_of[i] = cy * ncell + cx
    items = np.zeros(n + RUN, dtype=np.uint32)  # padded: a window's run is read RUN items at a time
    cell_start = counting_sort(cell_of, ncell * ncell, items)

    # Candidates (i, j), rank j < rank i, from every window into a buffer, then their
    # distances in one flat loop (testing each inside its window's short loop was ~1.15x
    # slower at N = 2500). Each j occurs at most once per window, so the buffer is
    # processed whenever fewer than n + RUN slots are left. The scratch is 32-bit and
    # about as long as the list (~3 pairs per disk at φ = 0.93): arrays past glibc's trim
    # threshold were page-faulted in at every build (N = 10 000, 8n int64: ~0.5 ms of a
    # 2.5 ms build).
    size = 2 * n + RUN + 16
    cand_i = np.empty(size, dtype=np.uint32)
    cand_j = np.empty(size, dtype=np.uint32)
    first = np.empty(4 * n + 16, dtype=np.uint32)
    second = np.empty(4 * n + 16, dtype=np.uint32)
    m = 0
    count = 0
    for i in range(n):
        if m + n + RUN > size:
            first, second, count = _keep_close(positions, radii, box_length, shift, skin, cand_i, cand_j, m,
                                               first, second, count)
            m = 0
        xi, yi, ri, rank_i = positions[i, 0], positions[i, 1], radii[i], rank[i]
        reach = 2.0 * ri + skin
        cy_lo = int(math.floor((yi - reach) / cell))
        cy_hi = int(math.floor((yi + reach) / cell))
        span_x = int(math.floor(2.0 * reach / cell)) + 2
        scan_all = cy_hi - cy_lo + 1 >= ncell or span_x >= ncell
        n_rows = ncell if scan_all else cy_hi - cy_lo + 1
        for row in range(n_rows):
            if scan_all:
                cyw = row
                cx_lo = 0
                width = ncell
            else:
                cyu = cy_lo + row
                ny = (cyu >= ncell) - (cyu < 0)  # cyu // ncell: the window is narrower than the box
                cyw = cyu - ny * ncell
                xc = xi - ny * shift  # this row's image is displaced by ny·s
                cx_lo = int(math.floor((xc - reach) / cell))
                width = int(math.floor((xc + reach) / cell)) - cx_lo + 1  # < ncell here
            # the cells of a row are contiguous in ``items``: the window is one run of
            # them, or two when it wraps around x (no per-cell work)
            lo = cx_lo  # cx_lo % ncell without an integer division (~30 cycles, per row)
            while lo < 0:
                lo += ncell
            while lo >= ncell:
                lo -= ncell
            base = cyw * ncell
            for run in range(2):
                if run == 0:
                    a = lo
                    b = min(lo + width, ncell)
                else:
                    a = 0
                    b = lo + width - ncell
                    if b <= 0:
                        break
                start = cell_start[base + a]
                length = cell_start[base + b] - start
                for u in range(RUN):  # a fixed trip count: no mispredicted loop exit
                    j = items[start + u]
                    cand_i[m] = i
                    cand_j[m] = j
                    m += (u < length) & (rank[j] < rank_i)  # branch-free: the tests are unpredictable
                for t in range(start + RUN, start + length):  # the rest of a long run (large disks)
                    j = items[t]
                    cand_i[m] = i
                    cand_j[m] = j
                    m += rank[j] < rank_i
    first, second, count = _keep_close(positions, radii, box_length, shift, skin, cand_i, cand_j, m,
                                       first, second, count)

    # CSR by the lower index, each row sorted
    row_start = np.zeros(n + 1, dtype=np.int64)
    for p in range(count):
        row_start[first[p] + 1] += 1
    for i in range(n):
        row_start[i + 1] += row_start[i]
    fill = row_start[:-1].copy()
    partners = np.empty(count, dtype=np.uint32)
    for p in range(count):
        partners[fill[first[p]]] = second[p]
        fill[first[p]] += 1
    for i in range(n):
        lo, hi = row_start[i], row_start[i + 1]
        for a in range(lo + 1, hi):  # insertion sort: rows are short
            v = partners[a]
            b = a - 1
            while b >= lo and partners[b] > v:
                partners[b + 1] = partners[b]
                b -= 1
            partners[b + 1] = v
    return row_start, partners


@numba.njit(cache=True)
def row_of_pairs(row_start):
    """The lower index i of every pair (P,), i.e. the CSR rows expanded."""
    first = np.empty(row_start[-1], dtype=np.uint32)
    for i in range(row_start.shape[0] - 1):
        for p in range(row_start[i], row_start[i + 1]):
            first[p] = i
    return first
