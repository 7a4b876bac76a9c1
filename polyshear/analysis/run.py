"""``analyze``: every analysis of one trajectory, or of several runs of one system pooled.

One trajectory goes through `polyshear.analysis.pipeline` (the streaming pass and the
results Dataset); a list of runs is accumulated run by run on shared radius bins and pooled
by `polyshear.analysis.ensemble.pool`, with between-run errors.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from polyshear import schema
from polyshear.analysis.ensemble import check_attrs, pool
from polyshear.analysis.pipeline import AnalysisOptions, accumulate, results_dataset, shared_radius_edges
from polyshear.errors import InputError


def analyze(ds, options: AnalysisOptions | None = None, progress: bool = False,
            num_workers: int | None = None, source: str = "", **changes) -> xr.Dataset:
    """All analyses of a trajectory as one results Dataset.

    Keyword arguments override ``options`` under the command line's names (``r_max=``,
    ``blocks=``, ``chunk=``, ``reference_range=``, ...) or the option fields'
    (`polyshear.analysis.keywords`); r_max/far_max left at their defaults follow the box.

    ``ds`` may be a list of trajectories: independent runs (distinct seeds) of one system,
    pooled by `polyshear.analysis.ensemble.pool` with between-run errors. A count of radius
    bins then gives edges shared by every run, from the distribution
    (`shared_radius_edges`); runs that differ in a physical parameter are refused
    (`InputError`, naming it) before any work.

    Parameters
    ----------
    ds : xarray.Dataset or list of xarray.Dataset
        A whole trajectory, or several runs of one system.
    options : AnalysisOptions, optional
        All parameters at once (default: the paper's).
    progress : bool
        Progress bars (widgets in a notebook).
    num_workers : int, optional
        Local threads (default: the active dask.distributed client, else dask's default).
    source : str
        The file(s) named in the results' ``source`` attribute.
    **changes
        Options by name: ``window``, ``stride``, ``affine_y``, ``relative``,
        ``radius_bins``, ``reference_range``, ``r_max``, ``n_r``, ``n_theta``,
        ``xy_extent``, ``n_xy``, ``far_offset``, ``far_max``, ``d2min_factor``,
        ``blocks``, ``chunk`` (or the `AnalysisOptions` field names).

    Returns
    -------
    xarray.Dataset
        The results (``data_schema/results.json``): values, counts and block-jackknife
        errors; for a list, also ``*_error_between_runs``, ``*_error_within_run``,
        ``n_runs`` and ``run_seeds``.
    """
    from polyshear.analysis import keywords
    from polyshear.trajectory import check_whole

    runs = list(ds) if isinstance(ds, (list, tuple)) else [ds]
    if not runs:
        raise InputError("analyze needs at least one trajectory")
    for run in runs:
        check_whole(run, "analyze")
    options = AnalysisOptions() if options is None else options
    options, box_note = keywords.resolve(options, min(float(r.attrs["box_length"]) for r in runs), changes)
    if isinstance(ds, (list, tuple)):
        res = _analyze_runs(runs, options, progress, num_workers, source)
        if box_note:
            res.attrs["box_defaults_note"] = box_note
        return res
    acc = accumulate(ds, options, progress=progress, num_workers=num_workers)
    res = results_dataset(acc, options, dict(ds.attrs), source=source)
    if box_note:
        res.attrs["box_defaults_note"] = box_note
    schema.validate(res, "results", source="analysis results")
    return res


def _analyze_runs(runs: list, options: AnalysisOptions, progress: bool, num_workers, source) -> xr.Dataset:
    import dataclasses

    attrs = [dict(d.attrs) for d in runs]
    check_attrs(attrs)
    if np.ndim(options.radius_bins) == 0:
        edges = shared_radius_edges(str(attrs[0].get("distribution", "exponential")),
                                    float(attrs[0].get("alpha", 10.0)), int(options.radius_bins))
        options = dataclasses.replace(options, radius_bins=tuple(map(float, edges)))
    parts = []
    for k, (d, a) in enumerate(zip(runs, attrs)):
        if progress:
            import sys

            print(f"run {k + 1} of {len(runs)} (seed {a.get('seed')})", file=sys.stderr)
        parts.append((accumulate(d, options, progress=progress, num_workers=num_workers), a))
    res = pool(parts, options, source=source)
    schema.validate(res, "results", source="pooled analysis results")
    return res


__all__ = ["analyze"]
