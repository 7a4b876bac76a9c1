"""The cached steps of the paper pipeline: one simulation per run, analyses on top.

Every step function here is registered with `pipeline.register` and runs on a dask
worker as ``fn(params, inputs, out)``: ``inputs`` are the data files of its input steps
(trajectories for analyses), ``out`` the file to write (atomically). The heavy lifting
is `polyshear.simulate.run_simulation` and `polyshear.analysis`; these functions only
choose parameters, call them and store small labelled results the figures draw.

An analysis step's parameters are only the settings it reads (`ANALYSIS_KEYS`) plus
the need's options, so changing, say, ``size_bins`` leaves the simulations and the
flow fields cached.

Results (all lengths in <R>):

- ``simulate`` → the trajectory (data_schema/trajectory.json).
- ``snapshot`` → one window of one run: ``radius`` (particle), ``position`` (particle,
  spatial) at the window start, ``displacement`` and ``nonaffine`` (particle, spatial)
  over the window; attrs box_length, start_strain, window.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from polyshear.paper import cache
from polyshear.paper.pipeline import Step, register
from polyshear.paper.presets import SYSTEMS, Settings
from polyshear.spec import SimulationSpec

# settings each analysis kind reads (everything else may change without invalidating it)
ANALYSIS_KEYS = {
    "snapshot": ("window",),
}


def simulation(settings: Settings, system: str, **changes) -> Step:
    """The simulation step of ``system`` under ``settings`` (``changes`` override the spec)."""
    spec = settings.spec(system, **changes)
    label = f"{system} n={spec.n} strain={spec.strain:g} {spec.dissipation} dt={spec.dt:g} seed={spec.seed}"
    return Step.make("simulate", spec.to_attrs(), label=label)


def analysis(settings: Settings, kind: str, system: str, options: dict | None = None,
             sim_changes: dict | None = None, inputs: list[Step] | None = None) -> Step:
    """Analysis ``kind`` of ``system``: parameters from the settings it reads + ``options``."""
    params = {k: _jsonable(getattr(settings, k)) for k in ANALYSIS_KEYS[kind]}
    params.update(options or {})
    params["system"] = system
    sources = inputs if inputs is not None else [simulation(settings, system, **(sim_changes or {}))]
    label = f"{system} " + " ".join(f"{k}={v}" for k, v in sorted((options or {}).items()))
    return Step.make(kind, params, sources, label=label.strip())


def request(need, settings: Settings) -> Step:
    return analysis(settings, need.analysis, need.system, dict(need.options))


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
            sims = [s for s in step.inputs if s.kind == "simulate"]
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


# --- step functions -------------------------------------------------------------------


@register("simulate", "nc")
def simulate(params, inputs, out):
    """Run (or resume) one simulation; the simulator writes its file atomically."""
    from polyshear.simulate import run_simulation

    spec = SimulationSpec(**params)
    resumed = out.with_name(out.name + ".partial").exists()
    run_simulation(spec, out, overwrite=False, progress=False)
    return dict(resumed=bool(resumed), n_frames=spec.n_frames)


@register("snapshot", "nc")
def snapshot(params, inputs, out):
    """One window from the middle of the run: positions, true and nonaffine displacements."""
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
