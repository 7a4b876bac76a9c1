"""Three choices the package made on its own, measured against the between-run error
(docs/dissipation.md, "The model's own choices"):

1. the background drag b₀/b = 0.001, 0.01 (default), 0.1 at α = 10 and bidisperse;
2. the flow-field frame: absolute nonaffine displacements (default) or relative to the
   reference disk's own (``--relative``), on the same runs;
3. "39 % of disks above R* for the narrowest distribution": α = 2 and α = 3 both.

    python benchmarks/model_choices.py [--preset quick] [--seeds 4] [--cache DIR] [--json FILE]

Every run is a `polyshear.paper.presets` system under the preset's settings (``quick``:
N = 800, strain 0.2–2.2 at γ̇ = 1e-3; contact model), seeds 0 … K−1, simulated once and
cached; analyses use the preset's options (`polyshear.paper.steps.analysis_options`) and
are pooled with `polyshear.analysis.ensemble.pool` (between-run errors from 3 runs on).
A change is quoted in units of the combined between-run error of the two pools.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from polyshear.analysis import accumulate, ensemble
from polyshear.paper import energy, presets, steps
from polyshear.simulate import run_simulation
from polyshear.trajectory import open_trajectory

DRAGS = (0.001, 0.01, 0.1)


def run(settings, system: str, seed: int, cache: Path, **changes) -> Path:
    spec = settings.spec(system, seed=seed, **changes)
    tag = "_".join(f"{k}{v:g}" for k, v in sorted(changes.items()))
    out = cache / f"{system}_{tag or 'default'}_s{seed}.nc"
    if not out.exists():
        t0 = time.perf_counter()
        run_simulation(spec, out, progress=False)
        print(f"simulated {out.name} in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return out


def options(settings, attrs: dict, relative: bool = False):
    params = {k: getattr(settings, k) for k in steps.ANALYSIS_KEYS["accumulate"]}
    opts = steps.analysis_options(params, str(attrs["distribution"]), float(attrs["alpha"]))
    return dataclasses.replace(opts, relative=relative)


def sums(path: Path, settings, relative: bool = False) -> tuple[dict, dict]:
    out = path.with_suffix(f".{'relative' if relative else 'absolute'}.npz")
    if out.exists():
        with np.load(out, allow_pickle=True) as z:
            acc = z["acc"].item()
        return acc, acc.pop("attrs")
    with open_trajectory(path) as ds:
        attrs = dict(ds.attrs)
        acc = accumulate(ds, options(settings, attrs, relative), num_workers=1)
    np.savez(out, acc=np.array({**acc, "attrs": attrs}, dtype=object))
    return acc, attrs


def pooled(paths, settings, relative: bool = False):
    parts = [sums(p, settings, relative) for p in paths]
    return ensemble.pool(parts, options(settings, parts[0][1], relative))


def scalar(res, name: str) -> tuple[float, float]:
    return float(res[name]), float(res[f"{name}_error_between_runs"])


def far_a2(res) -> tuple[float, float]:
    """Count-weighted mean of ⟨A₂,far⟩(R) over the bins and its between-run error (one number)."""
    n = np.asarray(res["disk_count"].values, dtype=float)
    a2, err = np.asarray(res["a2_far"].values, float), np.asarray(res["a2_far_error_between_runs"].values, float)
    ok = np.isfinite(a2) & np.isfinite(err)
    w = n[ok] / n[ok].sum()
    return float(np.sum(w * a2[ok])), float(np.sqrt(np.sum((w * err[ok]) ** 2)))


def curve_shift(a, b, name: str) -> float:
    """Largest |Δ| over radius bins in units of the bins' combined between-run error."""
    d = np.asarray(a[name].values, float) - np.asarray(b[name].values, float)
    e = np.hypot(np.asarray(a[f"{name}_error_between_runs"].values, float),
                 np.asarray(b[f"{name}_error_between_runs"].values, float))
    ok = np.isfinite(d) & np.isfinite(e) & (e > 0)
    return float(np.max(np.abs(d[ok]) / e[ok])) if ok.any() else float("nan")


def energy_of(paths, settings) -> dict:
    """Pooled σ_xy (elastic + viscous) and dissipation per area over the runs."""
    import xarray as xr

    recs = []
    for p in paths:
        with xr.open_dataset(p) as ds:
            area = ds.attrs["n"] / ds.attrs["box_length"] ** 2
            stress = float((ds.shear_stress + ds.get("viscous_shear_stress", 0.0)).mean())
            d = float((ds.dissipation_contact + ds.dissipation_drag).mean()) * area
            drag = float(ds.dissipation_drag.mean()) * area
        recs.append(dict(phi=0.0, per_area=dict(stress=dict(value=stress, error=None), dissipation=dict(value=d, error=None),
                                                drag=dict(value=drag, error=None))))
    return {q: energy.pooled(recs, q) for q in ("stress", "dissipation", "drag")}


def fmt(v: float, e: float, digits: int = 3) -> str:
    return f"{v:.{digits}g} ± {e:.2g}" if np.isfinite(e) else f"{v:.{digits}g}"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="quick")
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--cache", type=Path, default=Path("/tmp/model_choices"))
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    args.cache.mkdir(parents=True, exist_ok=True)
    settings = presets.resolve(args.preset, [])
    seeds = range(args.seeds)
    doc: dict = dict(preset=args.preset, seeds=list(seeds), drag={}, frame={}, narrowest={})

    print(f"## Background drag b₀/b ({args.preset} preset, {args.seeds} seeds per cell, between-run errors)\n")
    print("| system | b₀/b | R* | β | far ⟨A₂⟩ (×1e-3) | max shift of ⟨Δr²_NA⟩(R) vs 0.01 (σ) "
          "| max shift of ⟨A₂,far⟩(R) (σ) | σ_xy (×1e-3) | D per area (×1e-6) | drag share |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for system in ("alpha10", "bidisperse"):
        pools, paths = {}, {}
        for drag in DRAGS:
            paths[drag] = [run(settings, system, s, args.cache, background_drag=drag) for s in seeds]
            pools[drag] = pooled(paths[drag], settings)
        for drag in DRAGS:
            res, base = pools[drag], pools[0.01]
            en = energy_of(paths[drag], settings)
            a2, a2e = far_a2(res)
            row = dict(rstar=scalar(res, "rstar"), beta=scalar(res, "beta"), a2_far=(a2, a2e),
                       msd_shift=curve_shift(res, base, "msd"), a2_shift=curve_shift(res, base, "a2_far"),
                       stress=(en["stress"]["value"], en["stress"]["uncertainty"] or np.nan),
                       dissipation=(en["dissipation"]["value"], en["dissipation"]["uncertainty"] or np.nan),
                       drag_share=en["drag"]["value"] / en["dissipation"]["value"])
            doc["drag"][f"{system}/{drag:g}"] = row
            print(f"| {system} | {drag:g} | {fmt(*row['rstar'])} | {fmt(*row['beta'])} | "
                  f"{fmt(1e3 * a2, 1e3 * a2e)} | {row['msd_shift']:.2f} | {row['a2_shift']:.2f} | "
                  f"{fmt(1e3 * row['stress'][0], 1e3 * row['stress'][1])} | "
                  f"{fmt(1e6 * row['dissipation'][0], 1e6 * row['dissipation'][1])} | {100 * row['drag_share']:.2f} % |",
                  flush=True)

    print("\n## Flow-field frame: absolute (default) against relative to the reference disk, same runs\n")
    print("| system | frame | R* | far ⟨A₂⟩ (×1e-3) | max shift of ⟨A₂,far⟩(R) (σ) | fraction above R* |")
    print("|---|---|---|---|---|---|")
    for system in ("alpha10", "bidisperse"):
        paths = [run(settings, system, s, args.cache, background_drag=0.01) for s in seeds]
        absolute, relative = pooled(paths, settings), pooled(paths, settings, relative=True)
        for name, res in (("absolute", absolute), ("relative", relative)):
            a2, a2e = far_a2(res)
            row = dict(rstar=scalar(res, "rstar"), a2_far=(a2, a2e), a2_shift=curve_shift(res, absolute, "a2_far"),
                       fraction=scalar(res, "fraction_above_rstar_sampled"))
            doc["frame"][f"{system}/{name}"] = row
            print(f"| {system} | {name} | {fmt(*row['rstar'])} | {fmt(1e3 * a2, 1e3 * a2e)} | {row['a2_shift']:.2f} "
                  f"| {fmt(100 * row['fraction'][0], 100 * row['fraction'][1])} % |", flush=True)

    print("\n## \"39 % above R* for the narrowest distribution\": α = 2 and α = 3\n")
    print("| system | δ | R* | fraction above R* (sampled) | fraction (distribution) |")
    print("|---|---|---|---|---|")
    for system in ("alpha2", "alpha3"):
        paths = [run(settings, system, s, args.cache, background_drag=0.01) for s in seeds]
        res = pooled(paths, settings)
        row = dict(delta=float(res["delta_analytic"]), rstar=scalar(res, "rstar"),
                   fraction=scalar(res, "fraction_above_rstar_sampled"),
                   fraction_distribution=scalar(res, "fraction_above_rstar_distribution"))
        doc["narrowest"][system] = row
        print(f"| {system} | {row['delta']:.3f} | {fmt(*row['rstar'])} | "
              f"{fmt(100 * row['fraction'][0], 100 * row['fraction'][1])} % | "
              f"{fmt(100 * row['fraction_distribution'][0], 100 * row['fraction_distribution'][1])} % |", flush=True)
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1, default=float))


if __name__ == "__main__":
    main()
