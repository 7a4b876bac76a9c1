"""The cached steps of the paper pipeline: one simulation per run, analyses on top.

Every step function here is registered with `pipeline.register` and runs on a dask
worker as ``fn(params, inputs, out)``: ``inputs`` are the data files of its input steps,
``out`` the file to write (atomically). The heavy lifting is
`polyshear.simulate.run_simulation` and `polyshear.analysis`; these functions choose the
parameters, call them, and store results the figures draw.

- ``simulate`` → the trajectory (``data_schema/trajectory.json``).
- ``accumulate`` → `polyshear.analysis.accumulate` of one trajectory: the per-block sums
  of every analysis (``.npz``). The expensive pass over the frames.
- ``results`` → `polyshear.analysis.ensemble.pool` (``data_schema/results.json``) of
  one or more ``accumulate`` entries: several runs (independent seeds) are pooled, with
  between-run errors from 3 runs on, and ``blocks=k`` first keeps only each run's first
  k blocks (the first k/n_blocks of the strain), so the uncertainty-versus-strain study
  needs no new pass over the frames; ``far_offset`` likewise averages the far field from
  another start (the trade study's knob). The figures' system results are ``settings.seeds``
  runs (``seeds_broadest`` at α = 10), seeds ``seed`` … ``seed + K − 1``.
- ``paired`` → `polyshear.paired` windows of one trajectory (the trade study).
- ``snapshot`` → one window of one run for Fig. 1a: ``radius`` (particle), ``position``
  (particle, spatial) at the window start, ``displacement`` and ``nonaffine`` (particle,
  spatial) over the window; attrs box_length, start_strain, window.

A simulation that goes unstable (`polyshear.dynamics.UnstableError`, e.g. a trade variant
with too large a dt) is a result like any other: its entry is a marker file whose
``unstable`` attribute holds the message, and every step downstream of it writes a
marker with the same message instead of its data (`unstable_reason`). The trade study
reports such a variant as unstable; a figure that needs one stops with that message.

An analysis step's parameters are only the settings it reads (`ANALYSIS_KEYS`), so
changing, say, ``size_bins`` leaves the simulations and other analyses cached. Radius
bins are fixed by the distribution (`polyshear.analysis.pipeline.shared_radius_edges`:
log-spaced over its analytic range, padded 10 %; bidisperse: one bin per size), so runs
of one system with other N or seeds share bins and can be compared or pooled.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import xarray as xr

from polyshear.errors import RunLocked
from polyshear.paper import cache, pipeline
from polyshear.paper.pipeline import Step, register
from polyshear.paper.presets import Settings
from polyshear.spec import SimulationSpec

LOCK_POLL_SECONDS = 2.0  # how often a simulate step whose run another worker holds looks again
# settings each analysis kind reads (everything else may change without invalidating it)
ANALYSIS_KEYS = {
    "snapshot": ("window",),
    "accumulate": ("window", "r_max", "far_offset", "field_extent", "field_bin", "radial_bin", "angular_bins",
                   "size_bins", "n_blocks", "flow_frame"),
    "results": (),
    "paired": ("window", "r_max", "far_offset", "field_extent", "field_bin", "radial_bin", "angular_bins",
               "size_bins", "n_blocks"),
}


def simulation(settings: Settings, system: str, **changes) -> Step:
    """The simulation step of ``system`` under ``settings`` (``changes`` override the spec)."""
    spec = settings.spec(system, **changes)
    label = f"{system} n={spec.n} strain={spec.strain:g} {spec.dissipation} dt={spec.dt:g} seed={spec.seed}"
    kind = "simulate" if settings.source == "simulate" else "synthetic"
    return Step.make(kind, spec.to_attrs(), label=label)


def analysis(settings: Settings, kind: str, system: str, options: dict | None = None,
             sim_changes: dict | None = None, inputs: list[Step] | None = None) -> Step:
    """Analysis ``kind`` of ``system``: parameters from the settings it reads + ``options``."""
    params = {k: _jsonable(getattr(settings, k)) for k in ANALYSIS_KEYS[kind]}
    params.update(options or {})
    params["system"] = system
    sources = inputs if inputs is not None else [simulation(settings, system, **(sim_changes or {}))]
    label = f"{system} " + " ".join(f"{k}={v}" for k, v in sorted((options or {}).items()))
    return Step.make(kind, params, sources, label=label.strip())


def results(settings: Settings, system: str, sim_changes: dict | None = None, seeds=None,
            blocks: int | None = None, far_offset: float | None = None) -> Step:
    """The results Dataset of ``system``: ``seeds`` pooled (default: the settings' ensemble of
    the system, `Settings.run_seeds`; one run when ``sim_changes`` make a variant), or the
    first ``blocks`` of each; ``far_offset`` starts the far field elsewhere than the settings'
    (from the same per-block sums: no new pass over the frames)."""
    sim_changes = dict(sim_changes or {})
    if seeds is None:  # a variant of the run (trade study) stays one run; the system itself is an ensemble
        seeds = [sim_changes.pop("seed")] if "seed" in sim_changes else \
            ([settings.seed] if sim_changes else settings.run_seeds(system))
    seeds = list(seeds)
    accs = [analysis(settings, "accumulate", system, sim_changes={**sim_changes, "seed": int(seed)}) for seed in seeds]
    options = {"blocks": blocks} if blocks is not None else {}
    if far_offset is not None:
        options["far_offset"] = float(far_offset)
    label_bits = [f"seeds={','.join(map(str, seeds))}" if len(seeds) > 1 else "",
                  f"blocks={blocks}" if blocks is not None else "",
                  f"far_offset={far_offset:g}" if far_offset is not None else ""]
    step = analysis(settings, "results", system, options, inputs=accs)
    return Step(step.kind, step.params_json, step.inputs,
                f"{system} " + " ".join(filter(None, [accs[0].inputs[0].label.split(' ', 1)[1], *label_bits])))


def request(need, settings: Settings) -> Step:
    if need.analysis == "results":
        return results(settings, need.system, **dict(need.options))
    return analysis(settings, need.analysis, need.system, dict(need.options))


def analysis_options(params: dict, distribution: str, alpha: float):
    """`polyshear.analysis.AnalysisOptions` from an ``accumulate`` step's parameters."""
    from polyshear.analysis import AnalysisOptions, FieldGrid
    from polyshear.analysis.pipeline import shared_radius_edges

    r_max, extent = float(params["r_max"]), float(params["field_extent"])
    grid = FieldGrid(r_max=r_max, n_r=max(1, round(r_max / params["radial_bin"])), n_theta=int(params["angular_bins"]),
                     xy_extent=extent, n_xy=max(1, round(2 * extent / params["field_bin"])))
    bins = tuple(map(float, shared_radius_edges(distribution, alpha, int(params["size_bins"]))))
    return AnalysisOptions(window=float(params["window"]), radius_bins=bins, grid=grid,
                           far_offset=float(params["far_offset"]), far_max=r_max, n_blocks=int(params["n_blocks"]),
                           relative=params.get("flow_frame", "absolute") == "relative")


def steps_for(scene, settings: Settings) -> dict[str, Step]:
    """Named steps of a scene (its ``needs`` may return `Need` items or named steps)."""
    needs = scene.needs(settings)
    if isinstance(needs, dict):
        return needs
    return {need.name: request(need, settings) for need in needs}


def describe(scenes, plans, settings: Settings) -> str:
    """Text for ``--list``: each scene, what it needs, and the settings."""
    lines = []
    for scene in scenes:
        lines.append(f"{scene.name}: {scene.title}")
        for name, step in plans[scene.name].items():
            sims = [s for s in pipeline.closure([step]) if s.kind in ("simulate", "synthetic")]
            lines.append(f"    {name}: {step.describe()}" + "".join(f"\n        <- {s.describe()}" for s in sims))
    lines.append(f"settings ({settings.preset}): " + cache.canonical_json(settings.to_dict()))
    return "\n".join(lines)


def _jsonable(value):
    return list(value) if isinstance(value, tuple) else value


def _open(path):
    from polyshear.trajectory import open_trajectory

    return open_trajectory(path)


def _write_nc(ds: xr.Dataset, out) -> None:
    with cache.atomic_path(out) as tmp:
        ds.to_netcdf(tmp)


def unstable_reason(path) -> str:
    """The message of an unstable run if the entry at ``path`` is (or descends from) one, else ""."""
    path = str(path)
    if path.endswith(".npz"):
        with np.load(path) as z:
            return str(z["unstable"]) if "unstable" in z.files else ""
    with xr.open_dataset(path) as ds:
        return str(ds.attrs.get("unstable", ""))


def _propagate_unstable(inputs, out) -> dict | None:
    """If an input is unstable, write this step's marker (same message) and return its record."""
    for p in inputs:
        reason = unstable_reason(p)
        if reason:
            if str(out).endswith(".npz"):
                with cache.atomic_path(out) as tmp:
                    with open(tmp, "wb") as fh:
                        np.savez(fh, unstable=np.array(reason))
            else:
                _write_nc(xr.Dataset(attrs=dict(unstable=reason)), out)
            return dict(unstable=reason)
    return None


def warm_up(models=(("contact", "durian"),), analysis: bool = True) -> None:
    """Compile (or load from Numba's cache) the simulator and analysis kernels in this process.

    Run on every worker before the real steps so that no step's recorded wall time (the
    trade study's cost axis) includes compilation.
    """
    import tempfile
    from pathlib import Path

    from polyshear.simulate import run_simulation

    with tempfile.TemporaryDirectory(prefix="polyshear-warm-up-") as tmp:
        for dissipation, law in models:
            spec = SimulationSpec(distribution="exponential", alpha=2.0, n=30, strain=0.03, transient=0.01,
                                  strain_rate=1e-2, dissipation=dissipation, contact_law=law)
            run_simulation(spec, Path(tmp) / f"{dissipation}-{law}.nc", progress=False)
        if analysis:
            from polyshear.analysis import accumulate as accumulate_sums
            from polyshear.synthetic import synthetic_trajectory

            ds = synthetic_trajectory(n=200, n_frames=4, distribution="exponential", alpha=2.0, noise=0.01)
            small = dict(window=0.005, r_max=4.0, far_offset=1.0, field_extent=2.0, field_bin=1.0, radial_bin=1.0,
                         angular_bins=8, size_bins=3, n_blocks=2)
            accumulate_sums(ds, analysis_options(small, "exponential", 2.0), num_workers=1)


# --- step functions -------------------------------------------------------------------


@register("simulate", "nc")
def simulate(params, inputs, out):
    """Run (or resume) one simulation; the simulator writes its file atomically."""
    from polyshear.simulate import run_simulation

    from polyshear.dynamics import UnstableError

    spec = SimulationSpec(**params)
    resumed = out.with_name(out.name + ".partial").exists()
    try:
        while True:
            try:
                run_simulation(spec, out, overwrite=False, progress=False)
                break
            except RunLocked:
                # the same step still running elsewhere: dask may start a task again on another
                # worker while a thread it cancelled goes on (threads cannot be stopped); the run is
                # deterministic, so wait for it and then find the file complete (or resume it)
                time.sleep(LOCK_POLL_SECONDS)
    except UnstableError as exc:  # deterministic: cached as the result of these settings
        _write_nc(xr.Dataset(attrs=dict(unstable=str(exc))), out)
        return dict(unstable=str(exc))
    return dict(resumed=bool(resumed), n_frames=spec.n_frames)


@register("synthetic", "nc")
def synthetic(params, inputs, out):
    """A synthetic trajectory with the run's schedule (`polyshear.synthetic`): no physics.

    Random disks under exact affine shear, an A₂ = −0.002 pattern per frame around the
    largest 2 % of the disks (the paper's sign for large disks) and Gaussian noise.
    """
    from polyshear.synthetic import synthetic_trajectory

    spec = SimulationSpec(**params)
    ds = synthetic_trajectory(n=spec.n, n_frames=spec.n_frames, record_every=spec.record_every,
                              first_strain=spec.transient, distribution=spec.distribution, alpha=spec.alpha,
                              phi=spec.phi, a2=-0.002, n_sources=max(1, spec.n // 50), noise=0.002, seed=spec.seed)
    ds.attrs["seed"] = spec.seed
    _write_nc(ds, out)
    return dict(n_frames=spec.n_frames)


@register("accumulate", "npz")
def accumulate(params, inputs, out):
    """The per-block sums of every analysis of one trajectory (the expensive pass)."""
    if (marker := _propagate_unstable(inputs, out)) is not None:
        return marker
    import json

    from polyshear.analysis import accumulate as accumulate_sums

    with _open(inputs[0]) as ds:
        options = analysis_options(params, ds.attrs["distribution"], float(ds.attrs["alpha"]))
        # num_workers=1: local threads, never the distributed client this task runs on (a task
        # waiting on tasks of its own one-thread worker would deadlock)
        acc = accumulate_sums(ds, options, num_workers=1)
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()}
    arrays = {f"sums.{k}": v for k, v in acc["sums"].items()}
    arrays.update(edges=acc["edges"], ranges=np.asarray(acc["ranges"], dtype=float).reshape(-1, 2),
                  radius=acc["radius"], block_windows=acc["block_windows"], n_windows=np.int64(acc["n_windows"]),
                  attrs=np.array(json.dumps(attrs)), params=np.array(json.dumps(params)))
    with cache.atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return dict(n_windows=int(acc["n_windows"]))


def load_sums(path) -> tuple[dict, dict]:
    """(acc dict as `polyshear.analysis.accumulate` returns it, trajectory attrs) from an entry.

    The acc dict also holds ``params``, the ``accumulate`` step's parameters.
    """
    import json

    with np.load(path) as z:
        acc = dict(sums={k[5:]: z[k] for k in z.files if k.startswith("sums.")},
                   edges=z["edges"], ranges=tuple(map(tuple, z["ranges"])), radius=z["radius"],
                   block_windows=z["block_windows"], n_windows=int(z["n_windows"]), params=json.loads(str(z["params"])))
        attrs = json.loads(str(z["attrs"]))
    return acc, attrs


def first_blocks(parts: list[tuple[dict, dict]], blocks: int | None) -> list[tuple[dict, dict]]:
    """Each run's accumulation cut to its first ``blocks`` strain blocks (all for None)."""
    if blocks is None:
        return parts
    keep = slice(0, int(blocks))
    out = []
    for acc, attrs in parts:
        bw = np.asarray(acc["block_windows"])[keep]
        out.append(({**acc, "sums": {k: v[keep] for k, v in acc["sums"].items()}, "block_windows": bw,
                     "n_windows": int(bw.sum())}, {**attrs, "kept_blocks": int(blocks)}))
    return out


@register("results", "nc")
def results_step(params, inputs, out):
    """Every analysis result of one system (one run, seeds pooled, or the first blocks)."""
    if (marker := _propagate_unstable(inputs, out)) is not None:
        return marker
    from polyshear import schema
    from polyshear.analysis import ensemble

    parts = first_blocks([load_sums(p) for p in inputs], params.get("blocks"))
    acc0, attrs0 = parts[0]
    options = analysis_options(acc0["params"], attrs0["distribution"], float(attrs0["alpha"]))
    if "far_offset" in params:  # the far field is averaged here, from the per-block polar sums
        options = dataclasses.replace(options, far_offset=float(params["far_offset"]))
    res = ensemble.pool(parts, options, source=",".join(p.name for p in inputs))
    schema.validate(res, "results", source="pooled analysis results")
    radius = np.concatenate([acc["radius"] for acc, _ in parts])
    n_windows = sum(int(acc["n_windows"]) for acc, _ in parts)
    res.attrs["system"] = params["system"]
    res.attrs.update(sampling_errors(radius, float(res["rstar"]), float(res["rstar_error"])))
    res.attrs["runs"] = len(parts)
    res.attrs["analysed_strain"] = float(n_windows * options.window)  # summed over pooled runs
    _write_nc(res, out)
    return dict(rstar=_num(res["rstar"]), beta=_num(res["beta"]))


@register("paired", "nc")
def paired(params, inputs, out):
    """Paired windows (`polyshear.paired`) of one trajectory: ``params["variants"]`` is a
    list of [name, changes], the reference first."""
    from polyshear.paired import paired_windows

    if (marker := _propagate_unstable(inputs, out)) is not None:
        return marker
    with _open(inputs[0]) as ds:
        options = analysis_options(params, ds.attrs["distribution"], float(ds.attrs["alpha"]))
        res = paired_windows(ds, dict(params["variants"]), n_windows=int(params["n_windows"]), options=options)
        res.load()
    res.attrs["system"] = params["system"]
    _write_nc(res, out)
    return dict(n_windows=int(res.attrs["n_windows"]))


def sampling_errors(radius: np.ndarray, rstar: float, rstar_error: float, resamples: int = 200) -> dict:
    """Errors the results schema does not carry: δ of the sample (bootstrap over disks) and
    the fraction of disks above R* (R* ± its error: half the change of the fraction)."""
    rng = np.random.default_rng(12345)
    boot = rng.choice(radius, size=(resamples, radius.size), replace=True)
    out = dict(delta_sampled_error=float(np.std(boot.std(axis=1) / boot.mean(axis=1), ddof=1)))
    if np.isfinite(rstar) and np.isfinite(rstar_error):
        lo, hi = np.mean(radius > rstar - rstar_error), np.mean(radius > rstar + rstar_error)
        out["fraction_above_rstar_sampled_error"] = float(0.5 * abs(lo - hi))
    else:
        out["fraction_above_rstar_sampled_error"] = float("nan")
    return out


def _num(da):
    v = float(da)
    return v if np.isfinite(v) else None


@register("snapshot", "nc")
def snapshot(params, inputs, out):
    """One window from the middle of the run: positions, true and nonaffine displacements."""
    if (marker := _propagate_unstable(inputs, out)) is not None:
        return marker
    from polyshear.analysis.nonaffine import nonaffine_displacement, unwrapped_positions

    with _open(inputs[0]) as ds:
        na = nonaffine_displacement(ds, window=params["window"])
        w = na.sizes["window"] // 2
        a, b = int(na.start_frame[w]), int(na.end_frame[w])
        u = unwrapped_positions(ds.isel(frame=[a, b])).values
        result = xr.Dataset(
            dict(radius=ds["radius"].load(), position=ds["position"].isel(frame=a).drop_vars("frame").load(),
                 displacement=(("particle", "spatial"), u[1] - u[0]),
                 nonaffine=(("particle", "spatial"), na.isel(window=w).values)),
            attrs=dict(box_length=float(ds.attrs["box_length"]), start_strain=float(ds["strain"][a]),
                       window=float(params["window"]), system=params["system"]))
    _write_nc(result, out)
