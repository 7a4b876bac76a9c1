"""The energy steps of the paper pipeline: φ_c per system, runs at a fixed distance above
jamming, and each run's dissipation (Fig. 5 and the energy part of ``numbers``).

The published version of the paper says highly polydisperse samples dissipate energy at
a lower rate, partly because they jam at a higher φ_c. Two sets of runs separate the two
causes (``docs/dissipation.md``): the figures' own runs at the paper's φ, and runs at
φ = φ_c + ``jamming_distance`` for every system, φ_c measured first. Steps (cached like
every other, `polyshear.paper.pipeline`):

- ``jamming`` (JSON) → `polyshear.jamming.jamming_ensemble` of one distribution:
  ``jamming_seeds`` packings of ``jamming_n`` disks; φ_c per seed, mean and between-run error.
- ``simulate_above_jamming`` (NetCDF) → a run of the system's spec with φ = mean φ_c of
  its ``jamming`` input + ``distance``; every other parameter as the figures' runs.
  With ``source=synthetic`` (no physics) neither this nor ``jamming`` is built.
- ``dissipation`` (JSON) → one trajectory's mean input power and dissipation (contact and
  background drag) per disk and per unit area, with block-jackknife within-run errors
  over ``n_blocks`` strain blocks of frames, and the dissipation per disk versus R
  (`polyshear.disk_dissipation`) on ``disk_frames`` evenly spaced frames, binned on the
  system's shared radius edges. A trajectory without the energy variables (a synthetic
  one, or a file from polyshear < 0.4) gives a record saying so and no numbers.

`pooled` turns the per-seed records of one system into means with the between-run
error (leave-one-run-out jackknife, 3 runs or more) or the within-run one.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from polyshear import stats
from polyshear.paper import cache
from polyshear.paper.pipeline import Step, register
from polyshear.paper.steps import _open, simulation, unstable_reason

ENERGY_VARIABLES = ("input_power", "dissipation_contact", "dissipation_drag")
QUANTITIES = ("input_power", "dissipation", "dissipation_contact", "dissipation_drag")


def jamming(settings, system: str) -> Step:
    """The ``jamming`` step of ``system`` under ``settings``."""
    from polyshear.jamming import Protocol

    spec = settings.spec(system)
    seeds = list(range(settings.seed, settings.seed + settings.jamming_seeds))
    params = dict(distribution=spec.distribution, alpha=float(spec.alpha), n=int(settings.jamming_n), seeds=seeds,
                  contact_law=spec.contact_law, protocol=dataclasses.asdict(Protocol()))
    return Step.make("jamming", params, label=f"{system} phi_c n={settings.jamming_n} seeds={len(seeds)}")


def above_jamming(settings, system: str, seed: int) -> Step:
    """The run of ``system`` (seed ``seed``) at φ = φ_c + ``settings.jamming_distance``."""
    params = settings.spec(system, seed=int(seed)).to_attrs()
    params.pop("phi")
    params["distance"] = float(settings.jamming_distance)
    label = f"{system} phi=phi_c+{settings.jamming_distance:g} seed={seed}"
    return Step.make("simulate_above_jamming", params, (jamming(settings, system),), label=label)


def dissipation(settings, run: Step) -> Step:
    """The ``dissipation`` step of one run's trajectory step ``run``."""
    params = dict(n_blocks=int(settings.n_blocks), size_bins=int(settings.size_bins),
                  disk_frames=int(settings.disk_frames))
    return Step.make("dissipation", params, (run,), label=f"dissipation of {run.label}")


def needs(settings, systems) -> dict[str, Step]:
    """Named steps: ``SYSTEM/phi_c``, and ``SYSTEM/fixed_phi/SEED`` and
    ``SYSTEM/fixed_distance/SEED`` (dissipation records) for every seed of the system."""
    out = {}
    physics = settings.source != "synthetic"  # synthetic runs have no energy: no φ_c, no second runs
    for system in systems:
        if physics:
            out[f"{system}/phi_c"] = jamming(settings, system)
        for seed in settings.run_seeds(system):
            out[f"{system}/fixed_phi/{seed}"] = dissipation(settings, simulation(settings, system, seed=seed))
            if physics:
                out[f"{system}/fixed_distance/{seed}"] = dissipation(settings, above_jamming(settings, system, seed))
    return out


# --- step functions -------------------------------------------------------------------


@register("jamming", "json")
def jamming_step(params, inputs, out):
    """φ_c of one distribution over seeds (`polyshear.jamming`)."""
    from polyshear.jamming import Protocol, jamming_ensemble

    values, mean, error = jamming_ensemble(params["seeds"], distribution=params["distribution"],
                                           alpha=params["alpha"], n=params["n"], protocol=Protocol(**params["protocol"]),
                                           contact_law=params["contact_law"])
    cache.write_json(out, dict(phi_c=[float(v) for v in values], mean=mean,
                               error=None if not math.isfinite(error) else error, seeds=params["seeds"], n=params["n"],
                               error_kind="between-run standard error over seeds"))
    return dict(phi_c=mean)


@register("simulate_above_jamming", "nc")
def above_jamming_step(params, inputs, out):
    """A run at φ = φ_c + distance (φ_c: the mean of the ``jamming`` input)."""
    from polyshear.spec import SimulationSpec

    phi_c = float(cache.read_json(inputs[0])["mean"])
    spec = dict(params, phi=round(phi_c + float(params["distance"]), 6))
    spec.pop("distance")
    from polyshear.paper.steps import simulate

    return simulate(SimulationSpec(**spec).to_attrs(), [], out) | dict(phi=spec["phi"])


def _mean_and_error(values: np.ndarray, n_blocks: int) -> tuple[float, float | None]:
    """Mean over frames and its block-jackknife error over ``n_blocks`` contiguous blocks."""
    blocks = np.array_split(np.asarray(values, dtype=float), min(n_blocks, len(values)))
    sums = np.array([[b.sum(), b.size] for b in blocks])
    mean, err = stats.block_jackknife(lambda t: t[0] / t[1], sums.sum(axis=0), sums)
    err = float(err)
    return float(mean), err if math.isfinite(err) else None


@register("dissipation", "json")
def dissipation_step(params, inputs, out):
    """One trajectory's energy balance and dissipation per disk versus R (module docstring)."""
    reason = unstable_reason(inputs[0])
    if reason:  # an unstable run: a record saying so, as the other steps' markers do
        cache.write_json(out, dict(unstable=reason, note=f"unstable run: {reason}"))
        return dict(unstable=reason)
    from polyshear.analysis.pipeline import shared_radius_edges
    from polyshear.disk_dissipation import (
        disk_dissipation_by_radius,
        frame_disk_dissipation,
    )

    with _open(inputs[0]) as ds:
        a = ds.attrs
        doc = dict(n=int(a["n"]), phi=float(a["phi"]), seed=int(a["seed"]), box_length=float(a["box_length"]),
                   distribution=str(a["distribution"]), alpha=float(a["alpha"]), n_frames=int(ds.sizes["frame"]))
        missing = [v for v in ENERGY_VARIABLES if v not in ds]
        if missing:
            doc["note"] = f"no energy variables ({', '.join(missing)}): a synthetic or pre-0.4 trajectory"
            cache.write_json(out, doc)
            return dict(note=doc["note"])
        per_disk = {v: np.asarray(ds[v].values, dtype=float) for v in ENERGY_VARIABLES}
        per_disk["dissipation"] = per_disk["dissipation_contact"] + per_disk["dissipation_drag"]
        area = doc["n"] / doc["box_length"] ** 2
        doc["per_disk"], doc["per_area"] = {}, {}
        for name in QUANTITIES:
            mean, err = _mean_and_error(per_disk[name], int(params["n_blocks"]))
            doc["per_disk"][name] = dict(value=mean, error=err)
            doc["per_area"][name] = dict(value=mean * area, error=None if err is None else err * area)
        frames = np.unique(np.linspace(0, ds.sizes["frame"] - 1, max(2, int(params["disk_frames"]))).round().astype(int))
        per = frame_disk_dissipation(ds, frames)
        edges = shared_radius_edges(doc["distribution"], doc["alpha"], int(params["size_bins"]))
        r, mean, error, count = disk_dissipation_by_radius(np.asarray(ds.radius.values, dtype=float), per, edges)
    doc["error_kind"] = f"within-run: block jackknife over {params['n_blocks']} strain blocks of frames"
    doc["by_radius"] = dict(edges=edges.tolist(), radius_mean=_list(r), per_disk=_list(mean), error=_list(error),
                            count=count.tolist(), frames=frames.tolist(),
                            error_kind="within-run: standard error over the sampled frames")
    cache.write_json(out, doc)
    return dict(dissipation_per_area=doc["per_area"]["dissipation"]["value"])


def _list(x) -> list:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(x, dtype=float)]


# --- pooling over seeds ----------------------------------------------------------------


def pooled(records: list[dict], quantity: str = "dissipation", per: str = "per_area") -> dict:
    """Mean of ``quantity`` over one system's runs with its error: between runs (the
    leave-one-run-out jackknife) from 3 runs on, else the within-run errors combined."""
    rows = [r for r in records if per in r]
    if not rows:
        notes = sorted({r.get("note", "no data") for r in records})
        return dict(value=None, uncertainty=None, error="not measured", n_runs=0, reason="; ".join(notes))
    values = np.array([r[per][quantity]["value"] for r in rows], dtype=float)
    k = len(values)
    value = float(values.mean())
    if k >= stats.MIN_RUNS:
        loo = (values.sum() - values) / (k - 1)
        err = float(stats.between_runs(loo[:, None])[0][0])
        kind = f"between-run ({k} runs)"
    else:
        within = [r[per][quantity]["error"] for r in rows]
        err = None if any(e is None for e in within) else float(math.sqrt(sum(e * e for e in within)) / k)
        kind = f"within-run error only ({k} run{'s' if k != 1 else ''}: no between-run error)"
    return dict(value=value, uncertainty=err, error=kind, n_runs=k, phi=[r["phi"] for r in rows], reason=None)


def by_radius(records: list[dict]) -> dict:
    """Per-disk dissipation versus R over a system's runs: per bin, the mean of the runs'
    bin means, with the between-run error from 3 runs on, else the within-run errors combined."""
    rows = [r["by_radius"] for r in records if "by_radius" in r]
    if not rows:
        return {}

    def table(key):
        return np.array([[np.nan if v is None else v for v in row[key]] for row in rows], dtype=float)

    mean, radius, k = table("per_disk"), table("radius_mean"), len(rows)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # bins empty in every run stay NaN
        m, r = np.nanmean(mean, axis=0), np.nanmean(radius, axis=0)
        if k >= stats.MIN_RUNS:
            error, kind = np.nanstd(mean, axis=0, ddof=1) / np.sqrt(k), f"between-run ({k} runs)"
        else:
            error = np.sqrt(np.nansum(table("error") ** 2, axis=0)) / k
            kind = f"{rows[0]['error_kind']} ({k} run{'s' if k != 1 else ''}: no between-run error)"
    return dict(radius_mean=_list(r), per_disk=_list(m), error=_list(error),
                count=np.sum([row["count"] for row in rows], axis=0).tolist(), error_kind=kind)


__all__ = ["QUANTITIES", "above_jamming", "by_radius", "dissipation", "jamming", "needs", "pooled"]
