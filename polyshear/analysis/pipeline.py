"""Every analysis of one trajectory in one streaming pass, as one labelled results Dataset.

The windows are cut into ``n_blocks`` contiguous blocks of strain, and each block into
chunks of at most ``chunk_windows`` windows (fewer at large N: `windows_per_task`). One
dask task per chunk reads only its frames, computes the nonaffine displacements, and
returns sums and counts (⟨Δr²_NA⟩ and D²_min per radius bin, the pair binning of the flow
field per reference class); sums are added per block. Memory therefore stays at a few chunks of frames, whatever the
trajectory's length, and tasks run in parallel (the Numba kernels release the GIL).

Every error bar is a block jackknife over the strain blocks (leave one block out,
σ² = (B−1)/B Σ (θ_b − θ̄)²), which keeps the time correlations between windows. R* and β
are fitted with weights √(disks in the bin), which do not move with the blocking
(docs/statistics.md). A list of trajectories (runs of one system) is pooled by
`polyshear.analysis.ensemble.pool`, with between-run errors.

The layout of the result is ``data_schema/results.json`` (described in
``data_schema/README.md``); `results_dataset` computes the numbers from the block sums and
`polyshear.results` lays them out by the schema.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import xarray as xr

from polyshear import box, results, sizes
from polyshear.stats import block_jackknife
from polyshear.analysis import d2min as d2min_mod
from polyshear.analysis import fields, fits, nonaffine
from polyshear.analysis.compute import compute_tasks
from polyshear.errors import InputError

PAPER_RANGES = ((0.80, 0.84), (2.0, 2.8))
WEIGHTS = ("counts", "jackknife-errors")
ESTIMATORS = {"counts": ("fit weighted by sqrt(disks in the bin)", "log-log fit weighted by sqrt(disks in the bin)"),
              "jackknife-errors": ("fit weighted by 1/(block-jackknife error of the bin)",
                                   "log-log fit weighted by 1/(relative block-jackknife error of the bin)")}


@dataclass(frozen=True)
class AnalysisOptions:
    """Parameters of `analyze` (defaults: the paper's).

    Parameters
    ----------
    window : float
        Strain window Δγ of the nonaffine displacement, a whole multiple of the frame
        spacing (unit 1). Default 0.005: the paper's.
    stride : int, optional
        Frames between window starts (default: one window, non-overlapping windows).
    affine_y : {"start", "mid"}
        The y of the affine term Δγ·y·x̂: window-start (paper eq. 1, the default) or
        window-mid unwrapped position.
    relative : bool
        Flow fields of v_j − v_i (relative to the reference) instead of v_j (default False,
        the paper's).
    radius_bins : int or tuple of float
        Number of log-spaced radius bins over the sample (default 10), or their edges in ⟨R⟩.
    reference_ranges : tuple of (float, float), optional
        Reference radius ranges [lo, hi] of the flow fields (default: the paper's
        0.80–0.84 and 2.0–2.8, those that hold disks).
    grid : FieldGrid
        Binning of the flow fields (default: the paper's, r < 40, |x|, |y| < 20).
    far_offset : float
        The far field starts at r = R_i + far_offset (⟨R⟩). Default 6: the paper's.
    far_max : float
        The far field ends at r = far_max (⟨R⟩). Default 40: the paper's (reduced to L/2
        by `analyze` in a smaller box).
    d2min_factor : float
        D²_min neighbours: |d| < factor (R_i + R_j) at the window start. Default 1.2.
    n_blocks : int
        Contiguous strain blocks of the block-jackknife errors. Default 10.
    chunk_windows : int
        Windows per dask task (memory, not results). Default 50.
    rstar_degree : int
        Degree of the polynomial fitted to ⟨A₂,far⟩(R) for R*. Default 2: the paper's
        quadratic.
    """

    window: float = nonaffine.DEFAULT_WINDOW
    stride: int | None = None
    affine_y: str = "start"
    relative: bool = False
    radius_bins: int | tuple = 10
    reference_ranges: tuple | None = None
    grid: fields.FieldGrid = field(default_factory=fields.FieldGrid)
    far_offset: float = 6.0
    far_max: float = 40.0
    d2min_factor: float = d2min_mod.DEFAULT_FACTOR
    n_blocks: int = 10
    chunk_windows: int = 50
    rstar_degree: int = 2

    def check(self) -> None:
        nonaffine.check_affine_y(self.affine_y)
        d2min_mod.check_factor(self.d2min_factor)
        for name in ("n_blocks", "chunk_windows", "rstar_degree"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise InputError(f"{name} must be a whole number >= 1 (got {v!r})")
        if not (math.isfinite(self.far_offset) and math.isfinite(self.far_max) and self.far_max > 0):
            raise InputError(f"far-field limits must be finite, far_max > 0 (got {self.far_offset}, {self.far_max})")


def default_radius_edges(radius: np.ndarray, n_bins: int) -> np.ndarray:
    """Log-spaced edges over the radii; a discrete distribution (≤ n_bins sizes) gets one bin per size."""
    radius = np.asarray(radius, dtype=float)
    values = np.unique(radius)
    if values.size <= n_bins:
        mids = 0.5 * (values[1:] + values[:-1])
        return np.concatenate([[values[0] * 0.99], mids, [values[-1] * 1.01]])
    return np.geomspace(radius.min(), radius.max(), int(n_bins) + 1)


def default_ranges(radius: np.ndarray, distribution: str) -> tuple:
    """The paper's reference ranges: 0.80–0.84 and 2.0–2.8 (those that hold disks); bidisperse: each size ±1 %."""
    if distribution == "bidisperse":
        return tuple((v * 0.99, v * 1.01) for v in np.unique(np.round(radius, 12)))
    return tuple((lo, hi) for lo, hi in PAPER_RANGES if np.any((radius >= lo) & (radius <= hi)))


def plan_chunks(n_windows: int, n_blocks: int, chunk_windows: int) -> list[tuple[int, int, int]]:
    """(block, first window, end window) for every chunk; chunks never straddle blocks."""
    n_blocks = min(n_blocks, n_windows)
    bounds = np.linspace(0, n_windows, n_blocks + 1).round().astype(int)
    out = []
    for b in range(n_blocks):
        for w0 in range(bounds[b], bounds[b + 1], chunk_windows):
            out.append((b, w0, min(w0 + chunk_windows, bounds[b + 1])))
    return out


TASK_BYTES = 256 * 2**20  # working arrays of one chunk task: a large N gets shorter chunks
WINDOW_BYTES = 112  # per disk and window in `_chunk_sums`: frames, images, unwrapped, Δr_NA, copies


def windows_per_task(requested: int, n_disks: int) -> int:
    """Windows per chunk task: ``requested``, fewer when their arrays would pass `TASK_BYTES`
    (memory then stays bounded at any N; the sums per block are the same sums)."""
    return int(max(1, min(requested, TASK_BYTES // (WINDOW_BYTES * max(n_disks, 1)))))


def _chunk_sums(position, image, le_offset, strain, starts, ends, radius, bin_of, n_bins, box_length,
                classes, grid, affine_y, relative, d2min_factor):
    """Sums and counts of one chunk; frame arrays start at the chunk's first frame."""
    u = box.unwrap(position, image, box_length, le_offset)
    dstrain = strain[ends] - strain[starts]
    na_start = nonaffine.nonaffine_from_unwrapped(u[starts], u[ends], dstrain, "start")
    na = na_start if affine_y == "start" else nonaffine.nonaffine_from_unwrapped(u[starts], u[ends], dstrain, affine_y)
    sq = (na**2).sum(axis=-1)  # (W, N)
    inside = bin_of >= 0
    nb = n_bins
    msd = np.stack([np.bincount(bin_of[inside], weights=row[inside], minlength=nb) for row in sq]).sum(axis=0)
    count = np.bincount(bin_of[inside], minlength=nb) * len(starts)
    # x-shift between the two affine conventions: Δγ Δy / 2 (recorded, whichever is used)
    dy = u[ends, :, 1] - u[starts, :, 1]
    mid_shift_sq = float(((0.5 * dstrain[:, None] * dy) ** 2).sum())
    d2 = np.zeros(nb)
    d2_count = np.zeros(nb)
    pos0 = np.ascontiguousarray(position[starts], dtype=float)
    shifts = np.ascontiguousarray(le_offset[starts], dtype=float)
    for w in range(len(starts)):
        val, _ = d2min_mod.d2min_frame(pos0[w], na_start[w], radius, box_length, shifts[w], d2min_factor)
        good = inside & np.isfinite(val)
        d2 += np.bincount(bin_of[good], weights=val[good], minlength=nb)
        d2_count += np.bincount(bin_of[good], minlength=nb)
    pair = fields.bin_pairs(pos0, na, box_length, shifts, classes, grid, relative)
    return dict(msd=np.stack([count, msd], axis=-1), d2min=np.stack([d2_count, d2], axis=-1),
                mid_shift_sq=np.array([sq.size / 1.0, mid_shift_sq, float(sq.sum())]),
                polar=pair["polar"], xy=pair["xy"])


def accumulate(ds: xr.Dataset, options: AnalysisOptions = AnalysisOptions(), progress: bool = False,
               num_workers: int | None = None) -> dict:
    """Per-block sums of every analysis (see the module docstring), computed with dask.

    Parameters
    ----------
    ds : xarray.Dataset
        A whole trajectory (`polyshear.open_trajectory`).
    options : AnalysisOptions
        The analysis parameters.
    progress : bool
        A progress bar over the chunks.
    num_workers : int, optional
        Local threads (default: the active dask.distributed client, else dask's default).

    Returns
    -------
    dict
        ``sums`` (per-block arrays), ``edges`` (radius bin edges), ``ranges`` (reference
        ranges), ``radius``, ``n_windows`` and ``block_windows``: the input of
        `results_dataset` and `polyshear.analysis.ensemble.pool`.
    """
    import dask

    options.check()
    L = float(ds.attrs["box_length"])
    options.grid.check(L)
    record_every = float(ds.attrs["record_every"])
    strain = np.asarray(ds["strain"].values, dtype=float)
    if strain.size > 1 and not np.allclose(np.diff(strain), record_every, rtol=1e-6, atol=1e-12):
        raise InputError(f"frames are not spaced by record_every = {record_every:g} in strain")
    starts, ends = nonaffine.window_frames(ds.sizes["frame"], record_every, options.window, options.stride)
    radius = np.asarray(ds["radius"].values, dtype=float)
    distribution = str(ds.attrs.get("distribution", "exponential"))
    bins = options.radius_bins
    edges = default_radius_edges(radius, int(bins)) if np.ndim(bins) == 0 else np.asarray(bins, dtype=float)
    ranges = tuple(tuple(map(float, r)) for r in (default_ranges(radius, distribution)
                                                   if options.reference_ranges is None else options.reference_ranges))
    classes = fields.reference_classes(radius, ranges, edges)
    bin_of = np.searchsorted(edges, radius, side="right") - 1
    bin_of[radius == edges[-1]] = edges.size - 2
    bin_of[(bin_of < 0) | (bin_of >= edges.size - 1)] = -1
    n_bins = edges.size - 1
    plan = plan_chunks(starts.size, options.n_blocks, windows_per_task(options.chunk_windows, radius.size))
    n_blocks = plan[-1][0] + 1
    pos_a, img_a, off_a = ds["position"].data, ds["image"].data, ds["le_offset"].data
    token = dask.base.tokenize(str(ds.attrs), ds.sizes["frame"], asdict(options))
    tasks = []
    for k, (b, w0, w1) in enumerate(plan):
        f0, f1 = int(starts[w0]), int(ends[w1 - 1]) + 1
        call = dask.delayed(_chunk_sums, pure=True)
        tasks.append(call(pos_a[f0:f1], img_a[f0:f1], off_a[f0:f1], strain[f0:f1], starts[w0:w1] - f0,
                          ends[w0:w1] - f0, radius, bin_of, n_bins, L, classes, options.grid,
                          options.affine_y, options.relative, options.d2min_factor,
                          dask_key_name=f"polyshear-chunk-{k}-{token}"))
    parts = compute_tasks(tasks, progress, num_workers)
    sums = {}
    for (b, _, _), part in zip(plan, parts):
        for key, val in part.items():
            if key not in sums:
                sums[key] = np.zeros((n_blocks, *np.shape(val)))
            sums[key][b] += val
    block_windows = np.bincount([b for b, _, _ in plan], weights=[w1 - w0 for _, w0, w1 in plan], minlength=n_blocks)
    return dict(sums=sums, edges=edges, ranges=ranges, radius=radius, n_windows=int(starts.size),
                block_windows=block_windows, starts=starts, ends=ends, strain=strain,
                options=recorded_options(options))


def recorded_options(options: AnalysisOptions) -> dict:
    """The options that shape the sums, as plain values (`ensemble.check_runs` refuses runs
    whose options differ; the chunking and the blocking change no sum's meaning).

    Parameters
    ----------
    options : AnalysisOptions
        The options.

    Returns
    -------
    dict
        Option name → plain value, without ``chunk_windows``, ``n_blocks``, ``radius_bins``.
    """
    out = {k: v for k, v in asdict(options).items() if k not in ("chunk_windows", "n_blocks", "radius_bins")}
    out["grid"] = str(out["grid"])
    out["reference_ranges"] = str(out["reference_ranges"])
    return out


def shared_radius_edges(distribution: str, alpha: float, n_bins: int) -> np.ndarray:
    """Radius edges that every run of a system shares, from the distribution alone (a
    sample's radii, rescaled to mean 1, differ from run to run): ``n_bins`` log-spaced
    over the analytic range padded 10 %; bidisperse: one bin per size, split halfway.

    Parameters
    ----------
    distribution : str
        The radius distribution.
    alpha : float
        Its size ratio.
    n_bins : int
        Number of bins (exponential).

    Returns
    -------
    numpy.ndarray
        The bin edges in ⟨R⟩.
    """
    m = sizes.moments(distribution, float(alpha))
    if distribution == "bidisperse":
        return np.array([m["r_min"] / 1.1, 0.5 * (m["r_min"] + m["r_max"]), m["r_max"] * 1.1])
    return np.geomspace(m["r_min"] / 1.1, m["r_max"] * 1.1, int(n_bins) + 1)


def results_dataset(acc: dict, options: AnalysisOptions, attrs: dict, source: str = "",
                    weights: str = "counts") -> xr.Dataset:
    """The results Dataset (``data_schema/results.json``) from `accumulate`'s block sums.

    ``weights`` (`WEIGHTS`): how the fits of β and R* weigh the radius bins. "counts" (the
    default): √(disks in the bin), which does not move with the blocking
    (`fits.power_law_count_weighted`, `fits.rstar_count_weighted`; docs/statistics.md);
    "jackknife-errors": 1/(the bin's block-jackknife error), polyshear ≤ 0.3's estimator.

    Parameters
    ----------
    acc : dict
        `accumulate`'s output.
    options : AnalysisOptions
        The options it was accumulated with.
    attrs : dict
        The trajectory's global attributes (kept as ``trajectory_*``).
    source : str
        The trajectory file named in the provenance.
    weights : {"counts", "jackknife-errors"}
        Fit weights of β and R*.

    Returns
    -------
    xarray.Dataset
        The results (``data_schema/results.json``).
    """
    if weights not in WEIGHTS:
        raise InputError(f"weights must be one of {', '.join(WEIGHTS)} (got {weights!r})")
    s = acc["sums"]
    grid = options.grid
    edges, ranges, radius = acc["edges"], acc["ranges"], acc["radius"]
    n_named, n_bins = len(ranges), edges.size - 1
    blocks = {k: v for k, v in s.items()}
    total = {k: v.sum(axis=0) for k, v in s.items()}
    r_c = 0.5 * (grid.r_edges[1:] + grid.r_edges[:-1])

    # radius bins: disks per bin, their mean radius
    bin_of = np.searchsorted(edges, radius, side="right") - 1
    bin_of[radius == edges[-1]] = n_bins - 1
    ok = (bin_of >= 0) & (bin_of < n_bins)
    disk_count = np.bincount(bin_of[ok], minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        radius_mean = np.bincount(bin_of[ok], weights=radius[ok], minlength=n_bins) / disk_count
    range_mean = np.array([radius[(radius >= lo) & (radius <= hi)].mean() for lo, hi in ranges])
    ref_radius = np.concatenate([range_mean, radius_mean])

    msd, msd_err = block_jackknife(lambda t: fits.bin_means(t)[..., 0], total["msd"], blocks["msd"])
    d2, d2_err = block_jackknife(lambda t: fits.bin_means(t)[..., 0], total["d2min"], blocks["d2min"])
    if weights == "counts":
        beta, beta_err, prefactor = fits.power_law_count_weighted(radius_mean, msd, disk_count)
    else:
        beta, beta_err, prefactor = fits.power_law(radius_mean, msd, msd_err)

    field_mean, field_err = block_jackknife(lambda t: fits.bin_means(t)[..., 0], total["polar"], blocks["polar"])
    a2, a2_se, _ = fits.fit_a2(total["polar"])
    _, a2_jk = block_jackknife(lambda t: fits.fit_a2(t)[0], total["polar"], blocks["polar"])

    def far(t):
        return fits.far_field(fits.fit_a2(t)[0], r_c, ref_radius, options.far_offset, options.far_max)[0]

    a2_far, a2_far_err = block_jackknife(far, total["polar"], blocks["polar"])
    far_bins = fits.far_field(a2, r_c, ref_radius, options.far_offset, options.far_max)[1]
    xy_mean, xy_err = block_jackknife(fits.bin_means, total["xy"], blocks["xy"])

    bin_far, bin_far_err = a2_far[n_named:], a2_far_err[n_named:]
    if weights == "counts":
        def rstar_fit(f):
            return fits.rstar_count_weighted(radius_mean, f, disk_count, options.rstar_degree)
    else:  # the weights of the total's fit are kept in every leave-one-block-out fit
        weights_err = np.where(np.isfinite(bin_far_err) & (bin_far_err > 0), bin_far_err, np.nan)
        use_err = weights_err if np.isfinite(weights_err).sum() >= 2 else None

        def rstar_fit(f):
            return fits.zero_crossing(radius_mean, f, use_err, options.rstar_degree)
    rstar, coef, reason = rstar_fit(bin_far)

    def rstar_of(t):
        return rstar_fit(far(t)[n_named:])[0]

    error_note = ""
    if np.isfinite(rstar) and s["polar"].shape[0] >= 2:
        _, rstar_err = block_jackknife(rstar_of, total["polar"], blocks["polar"])
        rstar_err = float(rstar_err)
        if not np.isfinite(rstar_err):
            error_note = "R* is missing from some leave-one-block-out samples: no jackknife error"
    else:
        rstar_err = np.nan
        error_note = "needs R* and at least 2 blocks"
    frac_s, frac_d = fits.fraction_above(radius, rstar, attrs.get("distribution", "exponential"),
                                         float(attrs.get("alpha", 10.0)))

    ms = total["mid_shift_sq"]
    mid_rms = math.sqrt(ms[1] / ms[0]) if ms[0] else np.nan
    na_rms = math.sqrt(ms[2] / ms[0]) if ms[0] else np.nan

    range_disks = [np.sum((radius >= lo) & (radius <= hi)) for lo, hi in ranges]
    moments = sizes.moments(attrs.get("distribution", "exponential"), float(attrs.get("alpha", 10.0)))
    values = dict(
        disk_count=disk_count, radius_mean=radius_mean,
        msd=msd, msd_error=msd_err, msd_count=total["msd"][:, 0].astype(np.int64),
        d2min=d2, d2min_error=d2_err, d2min_count=total["d2min"][:, 0].astype(np.int64),
        size_radial_flow=field_mean[n_named:], size_radial_flow_error=field_err[n_named:],
        size_radial_flow_count=total["polar"][n_named:, ..., 0].astype(np.int64),
        size_a2=a2[n_named:], size_a2_error=a2_se[n_named:], size_a2_jackknife_error=a2_jk[n_named:],
        a2_far=bin_far, a2_far_error=bin_far_err, a2_far_bins=far_bins[n_named:],
        reference_disk_count=np.array(range_disks, dtype=np.int64), reference_radius_mean=range_mean,
        flow_x=xy_mean[..., 0], flow_y=xy_mean[..., 1], flow_x_error=xy_err[..., 0], flow_y_error=xy_err[..., 1],
        flow_count=total["xy"][..., 0].astype(np.int64),
        radial_flow=field_mean[:n_named], radial_flow_error=field_err[:n_named],
        radial_flow_count=total["polar"][:n_named, ..., 0].astype(np.int64),
        a2=a2[:n_named], a2_error=a2_se[:n_named], a2_jackknife_error=a2_jk[:n_named],
        reference_a2_far=a2_far[:n_named], reference_a2_far_error=a2_far_err[:n_named],
        beta=beta, beta_error=beta_err, msd_prefactor=prefactor,
        rstar=rstar, rstar_error=rstar_err, rstar_fit_coefficients=coef,
        fraction_above_rstar_sampled=frac_s, fraction_above_rstar_distribution=frac_d,
        delta_sampled=sizes.polydispersity(radius), delta_analytic=moments["delta"],
        mid_y_shift_rms=mid_rms, nonaffine_rms=na_rms,
        block_windows=acc["block_windows"].astype(np.int64),
    )
    return results.results_dataset(values, edges, ranges, options, acc["n_windows"], attrs, source,
                                   extra_attrs=dict(rstar=dict(reason=reason, estimator=ESTIMATORS[weights][0]),
                                                    rstar_fit_coefficients=dict(estimator=ESTIMATORS[weights][0]),
                                                    rstar_error=dict(note=error_note),
                                                    beta=dict(estimator=ESTIMATORS[weights][1])))


__all__ = ["WEIGHTS", "AnalysisOptions", "accumulate", "recorded_options", "results_dataset",
           "shared_radius_edges"]
