"""Nonaffine displacements over strain windows, exact under Lees–Edwards wrapping.

A window spans ``k`` frames (Δγ = k × record_every; other Δγ are refused). Windows start
every ``stride`` frames (default ``k``: consecutive, non-overlapping windows).

With u the unwrapped position of `polyshear.box` (u = (x + n_x L + n_y s, y + n_y L),
continuous in time, y from the bottom of the box as the imposed flow u = γ̇ y x̂), the
nonaffine displacement of disk i over a window from frame a to frame b is

    Δr_NA,i = u_i(b) − u_i(a) − Δγ · y_i · x̂,   Δγ = strain(b) − strain(a),

the paper's eq. 1. ``affine_y="start"`` (default, eq. 1 as written) takes y_i = u_y,i(a),
the unwrapped y at the window start; ``affine_y="mid"`` takes (u_y,i(a) + u_y,i(b)) / 2,
the trapezoidal estimate of ∫ γ̇ y dt. They differ by Δγ·Δy_i/2 in x, second order in the
window (the analyze output records its rms as ``mid_y_shift_rms``). The start-y form is
also what makes relative displacements exact: the window-start separation d of two
disks (any image) evolves as d + Δγ d_y x̂ + (Δr_NA,j − Δr_NA,i).

Shapes: position/image (frame, particle, spatial); results (window, particle, spatial).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from polyshear import box
from polyshear.errors import InputError

AFFINE_Y = ("start", "mid")
DEFAULT_WINDOW = 0.005


def window_frames(n_frames: int, record_every: float, window: float = DEFAULT_WINDOW,
                  stride: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Start and end frame indices of every window of strain ``window``.

    Raises `InputError` unless ``window`` is a positive whole multiple of the frame
    spacing ``record_every`` (to 1e-6 relative) and at least one window fits.

    Parameters
    ----------
    n_frames : int
        Frames in the trajectory.
    record_every : float
        Strain between frames.
    window : float
        Strain window Δγ.
    stride : int, optional
        Frames between window starts (default: the window's frames).

    Returns
    -------
    starts, ends : numpy.ndarray
        Frame indices of every window's start and end.
    """
    if not (isinstance(window, (int, float, np.floating)) and math.isfinite(window) and window > 0):
        raise InputError(f"window must be a positive strain (got {window!r})")
    k = round(window / record_every)
    if k < 1 or abs(k * record_every - window) > 1e-6 * window:
        raise InputError(
            f"window {window:g} is not a whole multiple of the frame spacing record_every = {record_every:g}")
    stride = k if stride is None else stride
    if isinstance(stride, bool) or int(stride) != stride or stride < 1:
        raise InputError(f"stride must be a whole number of frames >= 1 (got {stride!r})")
    starts = np.arange(0, n_frames - k, int(stride), dtype=np.int64)
    if starts.size == 0:
        raise InputError(f"window {window:g} ({k} frames) does not fit in {n_frames} frames")
    return starts, starts + k


def check_affine_y(affine_y: str) -> None:
    if affine_y not in AFFINE_Y:
        raise InputError(f"affine_y must be one of {', '.join(AFFINE_Y)} (got {affine_y!r})")


def nonaffine_from_unwrapped(u_start, u_end, dstrain, affine_y: str = "start") -> np.ndarray:
    """Δr_NA (W, N, 2) from unwrapped start/end positions (W, N, 2) and Δγ (W,)."""
    check_affine_y(affine_y)
    d = u_end - u_start
    y = u_start[..., 1] if affine_y == "start" else 0.5 * (u_start[..., 1] + u_end[..., 1])
    d[..., 0] -= np.asarray(dstrain, dtype=float)[:, None] * y
    return d


def unwrapped_positions(ds: xr.Dataset) -> xr.DataArray:
    """Unwrapped positions u(frame, particle, spatial), lazy if ``ds`` is dask-backed.

    Parameters
    ----------
    ds : xarray.Dataset
        A trajectory.

    Returns
    -------
    xarray.DataArray
        Continuous positions (frame, particle, spatial) in ⟨R⟩.
    """
    core = ["particle", "spatial"]
    L = float(ds.attrs["box_length"])
    u = xr.apply_ufunc(lambda pos, img, s: box.unwrap(pos, img, L, s), ds["position"], ds["image"], ds["le_offset"],
                       input_core_dims=[core, core, []], output_core_dims=[core],
                       dask="parallelized", output_dtypes=[float], keep_attrs=False,
                       dask_gufunc_kwargs=dict(allow_rechunk=True))
    return u.transpose("frame", "particle", "spatial").rename("unwrapped_position")


def nonaffine_displacement(ds: xr.Dataset, window: float = DEFAULT_WINDOW, affine_y: str = "start",
                           stride: int | None = None) -> xr.DataArray:
    """Δr_NA(window, particle, spatial) for every window (lazy for dask-backed input).

    Coordinates: ``start_frame``, ``end_frame``, ``start_strain``, ``dstrain`` per window.

    Parameters
    ----------
    ds : xarray.Dataset
        A trajectory (`polyshear.open_trajectory`).
    window : float
        Strain window Δγ, a whole multiple of ``record_every``.
    affine_y : {"start", "mid"}
        The y of the affine term: window-start (paper eq. 1) or window-mid.
    stride : int, optional
        Frames between window starts (default: the window).

    Returns
    -------
    xarray.DataArray
        ``nonaffine_displacement`` (window, particle, spatial) in ⟨R⟩.
    """
    check_affine_y(affine_y)
    starts, ends = window_frames(ds.sizes["frame"], float(ds.attrs["record_every"]), window, stride)
    u = unwrapped_positions(ds)
    # strain, time, step are indexed coordinates of frame: start and end would not align
    u = u.drop_vars([c for c in u.coords if c != "frame" and u[c].dims == ("frame",)])
    u0 = u.isel(frame=starts).rename(frame="window").drop_vars("window", errors="ignore")
    u1 = u.isel(frame=ends).rename(frame="window").drop_vars("window", errors="ignore")
    strain = ds["strain"].values
    dstrain = xr.DataArray(strain[ends] - strain[starts], dims="window")
    y0, y1 = (v.isel(spatial=1, drop=True) for v in (u0, u1))
    y = y0 if affine_y == "start" else 0.5 * (y0 + y1)
    affine = xr.concat([dstrain * y, xr.zeros_like(y)], dim="spatial").assign_coords(spatial=ds["spatial"])
    out = (u1 - u0 - affine).transpose("window", "particle", "spatial")
    out = out.assign_coords(
        window=np.arange(starts.size), start_frame=("window", starts), end_frame=("window", ends),
        start_strain=("window", strain[starts]), dstrain=dstrain)
    out.attrs.update(units="1", long_name="nonaffine displacement over the window, in units of <R>",
                     affine_y=affine_y, window_strain=float(window))
    return out.rename("nonaffine_displacement")
