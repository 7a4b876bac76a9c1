"""The mean nonaffine flow field around reference disks: pair binning and its grids.

For every window and every reference disk i (radius in a reference class), every other
disk j (j ≠ i; the reference's own motion is not part of its surroundings) at
window-start separation d = (x, y) (Lees–Edwards minimum image, offset of the window's
start frame) adds its nonaffine displacement v_j (or v_j − v_i with ``relative``) to

- the polar grid (r, θ), 0 < r = |d| < r_max, θ = atan2(y, x) ∈ (−π, π] the usual
  angle from the flow direction x̂: count, Σ v·r̂, Σ sin 2θ (for the A₂ fit);
- the Cartesian grid, the same pairs with |x|, |y| < xy_extent ≤ r_max (named
  reference ranges only): count, Σ v.

Weighting: every (reference, neighbour, window) triple counts once, and a bin's field
is Σ / count — so references with more neighbours in a bin weigh more there, the
natural pair average of the paper's "average over all particles j ... and over all
reference particles i". Bins with no pairs give NaN (their count, 0, is kept).

Shapes: classes C (named ranges first, then radius bins); polar sums
(C, n_r, n_theta, 3) = [count, Σ v·r̂, Σ sin 2θ]; Cartesian sums
(C_xy, n_xy, n_xy, 3) = [count, Σ v_x, Σ v_y] with C_xy = the number of named ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from polyshear import box
from polyshear.analysis import binning, kernels
from polyshear.errors import InputError


@dataclass(frozen=True)
class FieldGrid:
    """Binning of the flow field: polar r < r_max (n_r × n_theta), Cartesian |x|,|y| < xy_extent.

    Parameters
    ----------
    r_max : float
        Largest distance of the polar grid, ≤ L/2 (⟨R⟩). Default 40: the paper's.
    n_r : int
        Radial bins. Default 40 (width 1 ⟨R⟩).
    n_theta : int
        Angular bins, ≤ 360. Default 36 (10°).
    xy_extent : float
        Half side of the Cartesian grid, ≤ r_max (⟨R⟩). Default 20.
    n_xy : int
        Cartesian bins per side. Default 40.
    polar : bool
        Fill the polar grid too (default True; False leaves its sums zero, for speed).
    """

    r_max: float = 40.0
    n_r: int = 40
    n_theta: int = 36
    xy_extent: float = 20.0
    n_xy: int = 40
    polar: bool = True  # False: only the Cartesian grid (polar sums stay zero)

    def check(self, box_length: float) -> None:
        """Raise `InputError` unless the grid is valid and fits a box of side ``box_length``.

        Parameters
        ----------
        box_length : float
            Box side L (⟨R⟩): r_max must not exceed L/2.

        Raises `InputError` naming the first bad field.
        """
        for name in ("n_r", "n_theta", "n_xy"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise InputError(f"{name} must be a whole number >= 1 (got {v!r})")
        if self.n_theta > 360:
            raise InputError(f"n_theta must be <= 360 (got {self.n_theta})")
        # the binning's offsets into one class's grid are int32 (`pair_geometry.geometry`)
        if 3 * self.n_r * self.n_theta >= 2**31:
            raise InputError(f"n_r * n_theta must be below {2**31 // 3} (got {self.n_r * self.n_theta})")
        if 3 * self.n_xy**2 >= 2**31:
            raise InputError(f"n_xy**2 must be below {2**31 // 3} (got {self.n_xy**2})")
        for name in ("r_max", "xy_extent"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive length (got {v!r})")
        if self.r_max > box_length / 2:
            raise InputError(f"r_max = {self.r_max:g} exceeds half the box L/2 = {box_length / 2:g}")
        if self.xy_extent > self.r_max:
            raise InputError(f"xy_extent = {self.xy_extent:g} exceeds r_max = {self.r_max:g}")

    @property
    def r_edges(self) -> np.ndarray:
        return np.linspace(0.0, self.r_max, self.n_r + 1)

    @property
    def theta_edges(self) -> np.ndarray:
        return np.linspace(-np.pi, np.pi, self.n_theta + 1)

    @property
    def xy_edges(self) -> np.ndarray:
        return np.linspace(-self.xy_extent, self.xy_extent, self.n_xy + 1)


@dataclass(frozen=True)
class ReferenceClasses:
    """Which reference classes each disk belongs to (CSR), for C = n_named + n_bins classes."""

    class_ptr: np.ndarray
    class_idx: np.ndarray
    n_named: int
    n_classes: int


def reference_classes(radius: np.ndarray, ranges=(), bin_edges=()) -> ReferenceClasses:
    """Classes from named ranges [lo, hi] (inclusive; must hold disks) then radius bins [lo, hi).

    The last radius bin is closed on the right so that the largest disk is in it.

    Parameters
    ----------
    radius : numpy.ndarray
        Radii (N,).
    ranges : sequence of (float, float)
        Named reference ranges.
    bin_edges : sequence of float
        Radius bin edges.

    Returns
    -------
    ReferenceClasses
        Class membership (CSR) of every disk, named ranges first.
    """
    radius = np.asarray(radius, dtype=float)
    member = []
    for lo, hi in ranges:
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise InputError(f"reference range {lo:g}-{hi:g} is not an interval lo <= hi")
        inside = (radius >= lo) & (radius <= hi)
        if not inside.any():
            raise InputError(f"reference range {lo:g}-{hi:g} holds no disks "
                             f"(radii span {radius.min():.3g}-{radius.max():.3g})")
        member.append(inside)
    edges = np.asarray(bin_edges, dtype=float)
    if edges.size:
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0) or not np.all(np.isfinite(edges)):
            raise InputError("radius bin edges must be at least two increasing finite numbers")
        which = np.searchsorted(edges, radius, side="right") - 1
        which[radius == edges[-1]] = edges.size - 2
        for b in range(edges.size - 1):
            member.append(which == b)
    if not member:
        raise InputError("no reference classes: give reference ranges or radius bins")
    return _from_membership(np.stack(member, axis=1), len(ranges))


def _from_membership(m: np.ndarray, n_named: int) -> ReferenceClasses:
    """The CSR classes of a membership matrix m (N, C): each disk's classes in increasing order."""
    class_ptr = np.concatenate([[0], np.cumsum(m.sum(axis=1))]).astype(np.int64)
    class_idx = np.nonzero(m)[1].astype(np.int64)  # row-major: classes of disk 0, then disk 1, ...
    return ReferenceClasses(class_ptr, class_idx, n_named, m.shape[1])


def _membership(classes: ReferenceClasses) -> np.ndarray:
    """The membership matrix (C, N) of CSR classes: the inverse of `_from_membership`."""
    n = classes.class_ptr.size - 1
    member = np.zeros((classes.n_classes, n), dtype=bool)
    member[classes.class_idx, np.repeat(np.arange(n), np.diff(classes.class_ptr))] = True
    return member


def distinct_classes(classes: ReferenceClasses) -> tuple[ReferenceClasses, list[tuple[int, int]]]:
    """``classes`` without the members of any class that repeats an earlier one, and the
    (earlier, repeat) pairs whose sums are the same. A bidisperse run's named ranges (each
    size ±1 %) hold exactly the disks of its two radius bins: binned once, they are copied."""
    member = _membership(classes)
    first = {}
    copies = []
    for c in range(classes.n_classes):
        earlier = first.setdefault(member[c].tobytes(), c)
        if earlier != c:
            copies.append((earlier, c))
    if not copies:
        return classes, copies
    member[[c for _, c in copies]] = False
    return _from_membership(member.T, classes.n_named), copies


def polar_layers(classes: ReferenceClasses, stride: int, order=None) -> np.ndarray:
    """Each disk's class in every layer as an offset into the flat polar sums (class ×
    ``stride``; −1: none), (layers, N) int64.

    Classes go to the first layer holding none of their disks, so a layer gives a disk at
    most one class and a class lives in one layer: the binning's adds then run layer by
    layer with no loop over a disk's classes, and every accumulator entry still gets its
    terms in pair order (the bits are those of binning each class alone, whatever the
    layers). The radius bins go first: they split the disks, so they share the first layer
    and give every disk a class there, and the named ranges that overlap them take a
    sparse second one. Named ranges first would split the radius bins over both layers,
    and the binning is slower so (docs/performance.md, "Layers: the radius bins first").
    ``order``: the order in which the classes take their layers, if not that one."""
    member = _membership(classes)
    layers = [np.full(member.shape[1], -1, dtype=np.int64)]
    if order is None:
        order = [*range(classes.n_named, classes.n_classes), *range(classes.n_named)]
    for c in order:
        disks = member[c]
        layer = next((layer for layer in layers if (layer[disks] < 0).all()), None)
        if layer is None:
            layer = np.full(member.shape[1], -1, dtype=np.int64)
            layers.append(layer)
        layer[disks] = c * stride
    return np.stack(layers)


def empty_sums(n_classes: int, n_named: int, grid: FieldGrid) -> dict[str, np.ndarray]:
    """Zeroed accumulators: polar (C, n_r, n_theta, 3) = [count, Σ v·r̂, Σ sin 2θ],
    xy (C_xy, n_xy, n_xy, 3) = [count, Σ v_x, Σ v_y]."""
    return dict(polar=np.zeros((n_classes, grid.n_r, grid.n_theta, 3)),
                xy=np.zeros((n_named, grid.n_xy, grid.n_xy, 3)))


def cell_count(box_length: float, grid: FieldGrid) -> int:
    """Cells per side for the binning: small cells (≈ r_max/20, ≥ 1) trim the search to the circle."""
    return kernels.cells_per_side(box_length, max(grid.r_max / 20.0, 1.0))


def bin_pairs(pos, disp, box_length: float, shifts, classes: ReferenceClasses, grid: FieldGrid = FieldGrid(),
              relative: bool = False, sums: dict | None = None) -> dict[str, np.ndarray]:
    """Pair-bin the windows pos, disp (W, N, 2) with offsets shifts (W,) into ``sums`` (new if None).

    ``pos`` must be wrapped into [0, L)² (window-start positions); returns the sums.

    Parameters
    ----------
    pos : numpy.ndarray
        Window-start positions (W, N, 2) or (N, 2), wrapped into [0, L)² (⟨R⟩).
    disp : numpy.ndarray
        Nonaffine displacements, the shape of ``pos``.
    box_length : float
        Box side L.
    shifts : array_like
        Lees–Edwards offset of each window start (W,).
    classes : ReferenceClasses
        Which classes each disk belongs to (`reference_classes`).
    grid : FieldGrid
        The binning.
    relative : bool
        Bin v_j − v_i instead of v_j.
    sums : dict, optional
        Sums to add to in place (default: new ones).

    Returns
    -------
    dict
        ``polar`` (C, n_r, n_theta, 3) = [count, Σ v·r̂, Σ sin 2θ] and ``xy`` (named
        classes, n_xy, n_xy, 3) = [count, Σ v_x, Σ v_y].
    """
    pos = np.ascontiguousarray(pos, dtype=float)
    disp = np.ascontiguousarray(disp, dtype=float)
    if pos.ndim == 2:
        pos, disp = pos[None], disp[None]
    shifts = np.ascontiguousarray(np.atleast_1d(shifts), dtype=float)
    if pos.shape != disp.shape or pos.shape[-1] != 2 or shifts.shape != pos.shape[:1]:
        raise InputError(f"positions {pos.shape}, displacements {disp.shape} and offsets {shifts.shape} do not match")
    if pos.size and (pos.min() < 0 or pos.max() >= box_length):
        raise InputError("positions must be wrapped into [0, L)^2")
    grid.check(box_length)
    part = empty_sums(classes.n_classes, classes.n_named, grid)  # C-contiguous, so flat views
    # a class with the members of an earlier one gets the same adds in the same order: copied
    binned, copies = distinct_classes(classes)
    layers = polar_layers(binned, grid.n_r * grid.n_theta * 3)
    binning.bin_pairs_frames(pos, disp, float(box_length), shifts, binned.class_ptr, binned.class_idx, layers,
                             bool(relative), bool(grid.polar), float(grid.r_max), int(grid.n_r), int(grid.n_theta),
                             float(grid.xy_extent), int(grid.n_xy), int(classes.n_named),
                             cell_count(box_length, grid), part["polar"].reshape(-1), part["xy"].reshape(-1))
    for earlier, repeat in copies:
        part["polar"][repeat] = part["polar"][earlier]
        if repeat < classes.n_named:  # then so is the earlier one: both have a Cartesian grid
            part["xy"][repeat] = part["xy"][earlier]
    if sums is None:
        return part
    for key in part:
        sums[key] += part[key]
    return sums


def bin_pairs_reference(pos, disp, box_length: float, shift: float, classes: ReferenceClasses,
                        grid: FieldGrid = FieldGrid(), relative: bool = False) -> dict[str, np.ndarray]:
    """Slow, obviously right NumPy version of `bin_pairs` for one frame (all-pairs minimum image)."""
    pos = np.asarray(pos, dtype=float)
    disp = np.asarray(disp, dtype=float)
    sums = empty_sums(classes.n_classes, classes.n_named, grid)
    for i in range(pos.shape[0]):
        cls = classes.class_idx[classes.class_ptr[i]:classes.class_ptr[i + 1]]
        if cls.size == 0:
            continue
        d = box.minimum_image_array(pos - pos[i], box_length, shift)
        v = disp - disp[i] if relative else disp
        r = np.hypot(d[:, 0], d[:, 1])
        keep = (np.arange(pos.shape[0]) != i) & (r > 0)
        pol = keep & (r < grid.r_max)
        vr = (v[pol] * d[pol]).sum(axis=1) / r[pol]
        ir = np.minimum((r[pol] / grid.r_max * grid.n_r).astype(int), grid.n_r - 1)
        th = np.arctan2(d[pol, 1], d[pol, 0])
        it = np.minimum(((th + np.pi) / (2 * np.pi) * grid.n_theta).astype(int), grid.n_theta - 1)
        s2 = 2 * d[pol, 0] * d[pol, 1] / r[pol] ** 2
        xy = pol & (np.abs(d[:, 0]) < grid.xy_extent) & (np.abs(d[:, 1]) < grid.xy_extent)
        ix = np.minimum(((d[xy, 0] + grid.xy_extent) / (2 * grid.xy_extent) * grid.n_xy).astype(int), grid.n_xy - 1)
        iy = np.minimum(((d[xy, 1] + grid.xy_extent) / (2 * grid.xy_extent) * grid.n_xy).astype(int), grid.n_xy - 1)
        for c in cls:
            if grid.polar:
                np.add.at(sums["polar"][c], (ir, it), np.stack([np.ones_like(vr), vr, s2], axis=1))
            if c < classes.n_named:
                np.add.at(sums["xy"][c], (ix, iy), np.column_stack([np.ones(ix.size), v[xy]]))
    return sums
