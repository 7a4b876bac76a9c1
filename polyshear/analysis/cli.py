"""``python -m polyshear analyze TRAJ.nc [TRAJ2.nc ...] --out RESULTS.nc``: every analysis, one NetCDF file.

Several trajectories are independent runs (distinct seeds) of one system: they are pooled
(`polyshear.analysis.ensemble.pool`, radius edges shared from the distribution), and the
results carry between-run errors beside the within-run ones (none with fewer than 3 runs,
said in words). Runs that differ in a physical parameter are refused before any work.

Bad input (a file that is not a trajectory, a window that is not a multiple of the
frame spacing, an empty reference range, ...) is one line on stderr and exit status 2;
the output is written to a temporary file beside the target and renamed into place
only when complete, so nothing half-written is ever left under the target's name.

The output is checked before any work (`polyshear.analysis.output`): never one of the
inputs, never anything but a regular file that is a polyshear results file (replaced
only with ``--overwrite``), and the temporary file is created before the analysis so
that an unwritable folder or a name too long fails at once. The flow-field accumulators
are bounded (`output.check_memory`, ``MAX_ACCUMULATOR_BYTES``).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path



def _range(text: str) -> tuple[float, float]:
    """``LO-HI`` or ``LO:HI`` (radii are positive, so '-' is only the separator)."""
    try:
        lo, hi = (float(v) for v in text.split(":" if ":" in text else "-"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"reference range {text!r} is not LO-HI or LO:HI") from None
    return lo, hi


def _bins(text: str):
    parts = [p for p in text.split(",") if p.strip()]
    try:
        if len(parts) == 1:
            n = int(parts[0])
        else:
            return tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"radius bins {text!r}: give a count (10) or edges (0.5,1,2,5)") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"radius bins {text!r}: a count must be >= 1")
    return n


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("trajectory", nargs="+",
                   help="trajectory NetCDF file (data_schema/trajectory.json); several: runs of one system, pooled")
    p.add_argument("--out", required=True, help="results NetCDF file to write (data_schema/results.json); "
                   "never one of the inputs, and an existing results file only with --overwrite")
    p.add_argument("--overwrite", action="store_true", help="replace an existing polyshear results file at --out")
    p.add_argument("--no-validate", action="store_true",
                   help="trusted input: skip the per-frame check of positions and image counts "
                        "(the header and value checks of the per-frame scalars still run)")
    p.add_argument("--window", type=float, default=0.005, help="strain window, a multiple of the frame spacing (default 0.005)")
    p.add_argument("--stride", type=int, default=None, help="frames between window starts (default: the window, no overlap)")
    p.add_argument("--affine-y", choices=("start", "mid"), default="start",
                   help="y in the affine term: window-start unwrapped y (paper eq. 1, default) or window-mid")
    p.add_argument("--relative", action="store_true", help="flow field of displacements relative to the reference disk's own")
    p.add_argument("--radius-bins", type=_bins, default=10, help="number of log-spaced radius bins, or comma-separated edges")
    p.add_argument("--reference-range", type=_range, action="append", default=None, metavar="LO-HI",
                   help="reference radius range for the flow fields (repeatable; default 0.80-0.84 and 2.0-2.8, bidisperse: each size)")
    p.add_argument("--r-max", type=float, default=None, help="largest distance of the polar field (default min(40, L/2))")
    p.add_argument("--n-r", type=int, default=40, help="radial bins of the polar field (default 40)")
    p.add_argument("--n-theta", type=int, default=36, help="angular bins of the polar field (default 36)")
    p.add_argument("--xy-extent", type=float, default=None, help="half width of the Cartesian field (default min(20, r-max))")
    p.add_argument("--n-xy", type=int, default=40, help="bins per side of the Cartesian field (default 40)")
    p.add_argument("--far-offset", type=float, default=6.0, help="far field starts at R_i + this (default 6)")
    p.add_argument("--far-max", type=float, default=None, help="far field ends at this r (default min(40, L/2))")
    p.add_argument("--d2min-factor", type=float, default=1.2, help="D2min neighbours within factor*(R_i+R_j) (default 1.2)")
    p.add_argument("--blocks", type=int, default=10, help="jackknife blocks of strain windows (default 10)")
    p.add_argument("--chunk", type=int, default=50, help="windows per dask task (default 50)")
    p.add_argument("--workers", type=int, default=None, help="threads (default: dask's default)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from polyshear.analysis import ensemble, keywords, output
    from polyshear.analysis.pipeline import AnalysisOptions
    from polyshear.analysis.run import analyze
    from polyshear.trajectory import open_trajectory

    paths = list(args.trajectory)
    out = output.check_output(args.out, paths, overwrite=args.overwrite)
    chunk = max(1, int(args.chunk))
    # the flags' own names are analyze()'s keywords (polyshear.analysis.keywords); unset ones keep their defaults
    names = ("window", "stride", "affine_y", "relative", "radius_bins", "reference_range", "r_max", "n_r", "n_theta",
             "xy_extent", "n_xy", "far_offset", "far_max", "d2min_factor", "blocks", "chunk")
    given = {k: getattr(args, k) for k in names if getattr(args, k) is not None}
    with contextlib.ExitStack() as stack:
        datasets = []
        for path in paths:
            ds = open_trajectory(path, chunks={"frame": chunk}, validate=not args.no_validate)
            stack.callback(ds.close)
            datasets.append(ds)
        if len(datasets) > 1:
            ensemble.check_attrs([dict(d.attrs) for d in datasets])  # before the output file and any work
        box = min(float(d.attrs["box_length"]) for d in datasets)
        options, _ = keywords.resolve(AnalysisOptions(), box, given)
        for ds in datasets:
            output.check_memory(ds, options)
        with output.results_file(out) as tmp:  # the temporary file exists before the analysis starts
            t0 = time.perf_counter()
            source = ",".join(str(Path(p).resolve()) for p in paths)
            with output.reading(paths[0] if len(paths) == 1 else "one of " + ", ".join(paths)):
                res = analyze(datasets if len(datasets) > 1 else datasets[0],
                              progress=not args.no_progress, num_workers=args.workers, source=source, **given)
            res.attrs["wall_time_seconds"] = round(time.perf_counter() - t0, 3)
            output.write(res, tmp, out)
        frames = sum(d.sizes["frame"] for d in datasets)
    pooled = f", {len(paths)} runs pooled, between-run error of R* {float(res['rstar_error_between_runs']):.3g}" \
        if len(paths) > 1 else ""
    seconds = res.attrs["wall_time_seconds"]
    print(f"wrote {out} ({res.attrs['n_windows']} windows, R* = {float(res['rstar']):.3g}, "
          f"beta = {float(res['beta']):.3g}{pooled}) in {seconds:.1f} s, {frames / max(seconds, 1e-9):.1f} frames/s",
          file=sys.stderr)
    return 0
