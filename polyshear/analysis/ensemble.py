"""Pooling K independent runs (seeds) of one system, with errors from the scatter between runs.

Input: one ``(acc, attrs)`` pair per run — ``acc`` the per-block sums of
`polyshear.analysis.accumulate` (or `polyshear.paper.steps.load_sums`), ``attrs`` the
trajectory's global attributes. Runs must agree on every physical and analysis parameter
(`PHYSICAL`, the radius bins, reference ranges and the shapes of the sums) and have
distinct seeds; otherwise `InputError` names the first parameter that differs.

Estimate: the results of all runs' sums together (every strain block of every run side by
side, as `results_dataset` sees a single long run), so a pooled value is the same whether
a quantity is a ratio, a fit or a zero crossing. Runs are put in seed order first, so the
result does not depend on the order they are given in (sums are added in one order).

Errors, for every pooled quantity X (``docs/statistics.md``):

- ``X_error_within_run``: the block jackknife over all strain blocks of all runs (the
  pipeline's error; the schema's ``X_error`` / ``X_jackknife_error`` hold the same values);
- ``X_error_between_runs``: the leave-one-run-out jackknife — X of the pool without run k,
  for each k, through `polyshear.stats.between_runs`. NaN with fewer than 3 runs, the
  variable's ``note`` and the global ``between_run_error`` attribute saying so;
- ``n_runs`` (scalar), and ``run_seeds`` (run) in the order used.

R* and β: ``weights="counts"`` (the default, as in `analyze`) fits them with weights
√(disks in the bin), which do not move with the blocking; ``"jackknife-errors"`` keeps
polyshear ≤ 0.3's fits weighted by 1/(block-jackknife error). With count weights the
leave-one-run-out pools need no block errors, so each is evaluated on its total alone.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from polyshear import stats
from polyshear.analysis import pipeline
from polyshear.errors import InputError

# trajectory attributes that make two runs different systems (the seed must differ; the
# total strain may: a longer run only adds blocks)
PHYSICAL = ("distribution", "alpha", "n", "phi", "strain_rate", "dt", "dissipation", "contact_law",
            "background_drag", "solver_tolerance", "preconditioner", "record_every", "transient")

# pooled quantity → the schema's within-run (block-jackknife) error of it
WITHIN_RUN = {
    "msd": "msd_error", "d2min": "d2min_error", "size_radial_flow": "size_radial_flow_error",
    "size_a2": "size_a2_jackknife_error", "a2_far": "a2_far_error", "flow_x": "flow_x_error",
    "flow_y": "flow_y_error", "radial_flow": "radial_flow_error", "a2": "a2_jackknife_error",
    "reference_a2_far": "reference_a2_far_error", "rstar": "rstar_error",
}
WEIGHTS = pipeline.WEIGHTS
# float variables that are errors or bookkeeping, not estimates
_NOT_ESTIMATES = {"a2_error", "size_a2_error", "beta_error", "a2_far_bins", "delta_analytic"}


def _same(a, b) -> bool:
    if isinstance(a, (float, int, np.floating, np.integer)) and isinstance(b, (float, int, np.floating, np.integer)):
        return bool(np.isclose(float(a), float(b), rtol=1e-9, atol=0.0))  # attrs may carry float noise
    return str(a) == str(b)


def _windows(acc: dict) -> dict:
    """Window length and stride in frames, from the window starts and ends `accumulate` returns."""
    starts, ends = np.asarray(acc.get("starts", [])), np.asarray(acc.get("ends", []))
    if starts.size == 0:
        return {}
    return dict(window=int(ends[0] - starts[0]), stride=int(starts[1] - starts[0]) if starts.size > 1 else None)


def check_attrs(attrs_list) -> None:
    """Raise `InputError` unless the trajectory attributes are distinct seeds of one system
    (cheap: run before any accumulation).

    Parameters
    ----------
    attrs_list : sequence of dict
        The runs' global attributes.
    """
    if not attrs_list:
        raise InputError("pooling needs at least one run")
    attrs0 = attrs_list[0]
    for k, attrs in enumerate(attrs_list[1:], start=1):
        for name in PHYSICAL:
            a, b = attrs0.get(name), attrs.get(name)
            if not _same(a, b):
                raise InputError(f"runs 0 and {k} differ in {name} ({a!r} vs {b!r}): not one system")
    seeds = [int(attrs.get("seed", -1)) for attrs in attrs_list]
    if len(set(seeds)) != len(seeds):
        dup = next(s for s in seeds if seeds.count(s) > 1)
        raise InputError(f"two runs have seed {dup}: pooled runs must be independent (distinct seeds)")


def check_runs(runs) -> None:
    """Raise `InputError` unless the (acc, attrs) ``runs`` are distinct seeds of one system.

    Parameters
    ----------
    runs : sequence of (dict, dict)
        (accumulation, attributes) of each run; their analysis options must agree too.
    """
    if not runs:
        raise InputError("pooling needs at least one run")
    check_attrs([attrs for _, attrs in runs])
    acc0, attrs0 = runs[0]
    for k, (acc, attrs) in enumerate(runs[1:], start=1):
        params0, params = acc0.get("params"), acc.get("params")
        if params0 is not None and params is not None:
            for name in sorted(set(params0) | set(params)):
                if not _same(params0.get(name), params.get(name)):
                    raise InputError(f"runs 0 and {k} differ in analysis option {name} "
                                     f"({params0.get(name)!r} vs {params.get(name)!r})")
        for name in ("window", "stride"):
            a, b = _windows(acc0).get(name), _windows(acc).get(name)
            if a is not None and b is not None and a != b:
                raise InputError(f"runs 0 and {k} differ in analysis option {name} ({a} vs {b} frames)")
        opts0, opts = acc0.get("options"), acc.get("options")  # recorded by accumulate, if it does
        if opts0 is not None and opts is not None:
            for name in sorted(set(opts0) | set(opts)):
                if not _same(opts0.get(name), opts.get(name)):
                    raise InputError(f"runs 0 and {k} differ in analysis option {name} "
                                     f"({opts0.get(name)!r} vs {opts.get(name)!r})")
        if not np.array_equal(acc["edges"], acc0["edges"]):
            raise InputError(f"runs 0 and {k} differ in radius_bins (bin edges)")
        if tuple(map(tuple, acc["ranges"])) != tuple(map(tuple, acc0["ranges"])):
            raise InputError(f"runs 0 and {k} differ in reference_ranges")
        for key, val in acc0["sums"].items():
            if key not in acc["sums"] or acc["sums"][key].shape[1:] != val.shape[1:]:
                raise InputError(f"runs 0 and {k} differ in the grid of {key} (analysis options)")


def concatenate(runs) -> tuple[dict, dict]:
    """One accumulation holding every run's blocks in the given order (``runs`` checked by the caller).

    Parameters
    ----------
    runs : sequence of (dict, dict)
        (accumulation, attributes) of each run.

    Returns
    -------
    acc : dict
        One accumulation with every run's blocks.
    attrs : dict
        The first run's attributes, ``seed`` listing every run's.
    """
    acc0, attrs0 = runs[0]
    bw = [np.asarray(acc["block_windows"]) for acc, _ in runs]
    acc = dict(sums={key: np.concatenate([a["sums"][key] for a, _ in runs]) for key in acc0["sums"]},
               edges=acc0["edges"], ranges=acc0["ranges"],
               radius=np.concatenate([a["radius"] for a, _ in runs]),
               block_windows=np.concatenate(bw), n_windows=int(sum(b.sum() for b in bw)))
    attrs = dict(attrs0)
    attrs["seed"] = ",".join(str(a.get("seed")) for _, a in runs)
    return acc, attrs


def _estimates(ds: xr.Dataset) -> list[str]:
    """The float data variables of a results Dataset that are estimates (not errors or counts)."""
    return [name for name, da in ds.data_vars.items()
            if da.dtype.kind == "f" and not name.endswith("_error") and name not in _NOT_ESTIMATES]


def _one_block(acc: dict) -> dict:
    """``acc`` with its blocks summed into one (for estimates that need no block errors)."""
    return {**acc, "sums": {k: v.sum(axis=0, keepdims=True) for k, v in acc["sums"].items()},
            "block_windows": np.asarray(acc["block_windows"]).sum(keepdims=True)}


def results(acc: dict, options: pipeline.AnalysisOptions, attrs: dict, weights: str = "counts",
            source: str = "", errors: bool = True) -> xr.Dataset:
    """The results Dataset of one accumulation with the chosen fit weights of R* and β
    (`WEIGHTS`: "counts", the default and `analyze`'s, or "jackknife-errors").
    ``errors=False`` skips the within-run errors (the estimates are the same).

    Parameters
    ----------
    acc : dict
        An accumulation.
    options : AnalysisOptions
        Its options.
    attrs : dict
        The trajectory's attributes.
    weights : {"counts", "jackknife-errors"}
        Fit weights of β and R*.
    source : str
        The files named in the provenance.
    errors : bool
        Compute the within-run errors.

    Returns
    -------
    xarray.Dataset
        The results.
    """
    acc = acc if errors or weights != "counts" else _one_block(acc)  # jackknife-error weights need the blocks
    return pipeline.results_dataset(acc, options, attrs, source=source, weights=weights)


def pool(runs, options: pipeline.AnalysisOptions | None = None, weights: str = "counts",
         source: str = "") -> xr.Dataset:
    """Results of K runs of one system pooled, with within-run and between-run errors.

    ``runs``: (acc, attrs) pairs (see the module docstring). Returns the results Dataset
    (``data_schema/results.json``) of all runs together plus, for every estimate X,
    ``X_error_between_runs`` and (where the schema has a block-jackknife error)
    ``X_error_within_run``, and ``n_runs`` / ``run_seeds``. ``weights``: how R* and β
    are fitted (see `results`); one run alone gives `analyze`'s results with them.

    Parameters
    ----------
    runs : sequence of (dict, dict)
        (`polyshear.analysis.accumulate` output, trajectory attributes) of each run, on
        shared radius bins.
    options : AnalysisOptions, optional
        The options of the accumulation (default: the paper's).
    weights : {"counts", "jackknife-errors"}
        Fit weights of β and R*.
    source : str
        The files named in the provenance.

    Returns
    -------
    xarray.Dataset
        The pooled results with between-run and within-run errors.
    """
    options = pipeline.AnalysisOptions() if options is None else options
    runs = [(acc, dict(attrs)) for acc, attrs in runs]
    check_runs(runs)
    runs.sort(key=lambda r: int(r[1].get("seed", 0)))
    acc, attrs = concatenate(runs)
    res = results(acc, options, attrs, weights, source=source)
    k = len(runs)
    names = _estimates(res)
    if k >= stats.MIN_RUNS:
        loo = [results(concatenate(runs[:j] + runs[j + 1:])[0], options, attrs, weights, errors=False)
               for j in range(k)]
    for name in names:
        da = res[name]
        if k >= stats.MIN_RUNS:
            err, note = stats.between_runs(np.stack([np.asarray(d[name].values, dtype=float) for d in loo]))
        else:
            err, note = np.full(da.shape, np.nan), stats.FEWER_THAN_MIN
        res[f"{name}_error_between_runs"] = (da.dims, err, {
            "units": da.attrs.get("units", "1"),
            "long_name": f"between-run error of {name}",
            "description": f"between-run standard error of {name} (leave-one-run-out jackknife over {k} runs)",
            **({"note": note} if note else {})})
        if name in WITHIN_RUN and WITHIN_RUN[name] in res:
            within = res[WITHIN_RUN[name]]
            res[f"{name}_error_within_run"] = (da.dims, within.values, {
                "units": da.attrs.get("units", "1"),
                "long_name": f"within-run error of {name}",
                "description": f"within-run standard error of {name} (block jackknife over the {res.sizes['block']} "
                               f"strain blocks of all runs; same values as {WITHIN_RUN[name]})",
                **({"note": within.attrs["note"]} if within.attrs.get("note") else {})})
    res["n_runs"] = ((), np.int64(k), {"units": "1", "long_name": "number of independent runs pooled"})
    res["run_seeds"] = ("run", np.array([int(a.get("seed", -1)) for _, a in runs], dtype=np.int64),
                        {"units": "1", "long_name": "seed of each pooled run, in the order their blocks are stored"})
    res.attrs["n_runs"] = k
    res.attrs["between_run_error"] = stats.FEWER_THAN_MIN if k < stats.MIN_RUNS else \
        f"leave-one-run-out jackknife over {k} runs"
    return res


__all__ = ["PHYSICAL", "WEIGHTS", "WITHIN_RUN", "check_attrs", "check_runs", "concatenate", "pool", "results"]
