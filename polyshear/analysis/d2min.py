"""D²_min (Falk & Langer, Phys. Rev. E 57, 7192 (1998)) per disk and window.

For disk i over a window, with d_j the window-start separations of its neighbours j
(Lees–Edwards minimum image) and d'_j the end ones,

    D²_min,i = min_J Σ_j |d'_j − J d_j|² / n_i,

the mean squared residual per neighbour of the best local affine map J (units ⟨R⟩²).
Falk and Langer sum without dividing; dividing by n_i makes disks with many neighbours
(large ones, in a polydisperse packing) comparable with small ones.

Neighbour rule (size-aware): j is a neighbour of i when |d_j| < factor·(R_i + R_j),
default factor 1.2 (contacts plus the first near-contacts; a fixed cutoff would give a
radius-5 disk dozens of neighbours and a radius-0.5 disk none). Disks with fewer than
3 neighbours, or collinear ones, get NaN.

Inputs: window-start wrapped positions (N, 2), nonaffine displacements (N, 2) with the
window-start y (eq. 1), radii (N,); d'_j = d_j + Δγ d_j,y x̂ + (Δr_NA,j − Δr_NA,i)
exactly, and the affine part drops out of D²_min, so the kernel uses d_j + Δr_NA,j − Δr_NA,i.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from polyshear import box
from polyshear.analysis import kernels, nonaffine
from polyshear.errors import InputError
from polyshear.validate import check_kernel_input

DEFAULT_FACTOR = 1.2


def check_factor(factor: float) -> None:
    if not (isinstance(factor, (int, float, np.floating)) and math.isfinite(factor) and 0 < factor <= 3):
        raise InputError(f"D2min neighbour factor must lie in (0, 3] (got {factor!r})")


def d2min_frame(pos, disp, radius, box_length: float, shift: float,
                factor: float = DEFAULT_FACTOR) -> tuple[np.ndarray, np.ndarray]:
    """(D²_min (N,), neighbour count (N,)) for one window. See the module docstring.

    Parameters
    ----------
    pos : numpy.ndarray
        Window-start positions (N, 2), wrapped (⟨R⟩).
    disp : numpy.ndarray
        True displacements over the window (N, 2).
    radius : numpy.ndarray
        Radii (N,).
    box_length : float
        Box side L.
    shift : float
        Lees–Edwards offset at the window start.
    factor : float
        Neighbours within factor (R_i + R_j).

    Returns
    -------
    d2min : numpy.ndarray
        D²_min per neighbour (N,) in ⟨R⟩², NaN with fewer than 2 neighbours.
    neighbours : numpy.ndarray
        Neighbour count (N,).
    """
    check_factor(factor)
    pos = np.ascontiguousarray(pos, dtype=float)
    disp = np.ascontiguousarray(disp, dtype=float)
    radius = np.ascontiguousarray(radius, dtype=float)
    if pos.shape != disp.shape or pos.shape != (radius.size, 2):
        raise InputError(f"positions {pos.shape}, displacements {disp.shape}, radii {radius.shape} do not match")
    check_kernel_input(pos, box_length, shift, radius, disp)  # the kernel indexes cells with these
    reach = factor * 2.0 * radius.max()
    if reach > box_length / 2:
        raise InputError(f"D2min neighbour reach {reach:g} exceeds half the box {box_length / 2:g}")
    out = np.empty(radius.size)
    n_neigh = np.empty(radius.size, dtype=np.int64)
    nc = kernels.cells_per_side(box_length, max(reach / 2, 1.0))
    kernels.d2min_frame(pos, disp, radius, float(box_length), float(shift), float(factor), nc, out, n_neigh)
    if n_neigh.max(initial=0) > kernels.NEIGHBOUR_CAP:
        raise InputError(f"D2min neighbour factor {factor:g} gives over {kernels.NEIGHBOUR_CAP} neighbours per disk")
    return out, n_neigh


def d2min_reference(pos, disp, radius, box_length: float, shift: float, factor: float = DEFAULT_FACTOR) -> np.ndarray:
    """Slow NumPy version of `d2min_frame` (all-pairs minimum image, lstsq per disk)."""
    pos, disp, radius = (np.asarray(a, dtype=float) for a in (pos, disp, radius))
    out = np.full(radius.size, np.nan)
    for i in range(radius.size):
        d0 = box.minimum_image_array(pos - pos[i], box_length, shift)
        near = np.hypot(d0[:, 0], d0[:, 1]) < factor * (radius[i] + radius)
        near[i] = False
        if near.sum() < 3:
            continue
        a = d0[near]
        b = a + disp[near] - disp[i]
        jt, *_ = np.linalg.lstsq(a, b, rcond=None)  # b ≈ a @ Jᵀ
        out[i] = np.sum((b - a @ jt) ** 2) / near.sum()
    return out


LOAD_BYTES = 256 * 2**20  # frames read per compute: one round trip to a cluster per group, not per window


def d2min_windows(ds: xr.Dataset, window: float = nonaffine.DEFAULT_WINDOW, factor: float = DEFAULT_FACTOR,
                  stride: int | None = None) -> xr.DataArray:
    """D²_min(window, particle) for every window of a trajectory (computed eagerly).

    Parameters
    ----------
    ds : Dataset
        A whole trajectory (`polyshear.open_trajectory`); a subset of particles is refused
        (it would change every neighbourhood).
    window : float
        Strain window Δγ, a whole multiple of ``record_every``.
    factor : float
        Neighbours within ``factor`` (R_i + R_j) at the window start, in (0, 3].
    stride : int, optional
        Frames between window starts (default: the window, no overlap).

    Returns
    -------
    DataArray
        ``d2min`` (window, particle) in ⟨R⟩², NaN for fewer than 3 neighbours, with the
        coordinates ``start_frame``, ``start_strain`` and ``radius``.

    The frames are read in a few groups of windows (about ``LOAD_BYTES`` each), each in one
    compute, so a dask.distributed client is asked a few times, not once per window.
    """
    from polyshear.trajectory import check_whole

    check_factor(factor)
    check_whole(ds, "D2min")
    starts, ends = nonaffine.window_frames(ds.sizes["frame"], float(ds.attrs["record_every"]), window, stride)
    L = float(ds.attrs["box_length"])
    radius = np.asarray(ds["radius"].values)
    strain = np.asarray(ds["strain"].values)
    frame_bytes = 2 * 16 * radius.size
    per_group = max(1, LOAD_BYTES // (2 * frame_bytes))
    data = ds[["position", "image", "le_offset"]].drop_vars(["strain", "time", "step"], errors="ignore")
    out = np.empty((starts.size, radius.size))
    for g0 in range(0, starts.size, per_group):
        s, e = starts[g0:g0 + per_group], ends[g0:g0 + per_group]
        frames = np.unique(np.concatenate([s, e]))
        f = data.isel(frame=frames).load()  # one compute for the whole group
        pos, img, off = f["position"].values, f["image"].values, f["le_offset"].values
        u = box.unwrap(pos, img, L, off)
        ia, ib = np.searchsorted(frames, s), np.searchsorted(frames, e)
        na = nonaffine.nonaffine_from_unwrapped(u[ia], u[ib], strain[e] - strain[s], "start")
        for k in range(s.size):
            out[g0 + k] = d2min_frame(pos[ia[k]], na[k], radius, L, float(off[ia[k]]), factor)[0]
    return xr.DataArray(out, dims=("window", "particle"), name="d2min",
                        coords=dict(window=np.arange(starts.size), particle=ds["particle"].values,
                                    radius=("particle", radius),
                                    start_frame=("window", starts), start_strain=("window", strain[starts])),
                        attrs=dict(units="1", long_name="D²_min / ⟨R⟩²", description="D2min per neighbour, in units of <R>^2",
                                   neighbour_factor=float(factor), window_strain=float(window)))
