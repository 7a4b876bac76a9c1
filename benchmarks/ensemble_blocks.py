"""Per-run and pooled R*, β, fraction above R* of K runs of one system, and how the
within-run (block-jackknife) error changes with the strain per block (docs/statistics.md).

    python benchmarks/ensemble_blocks.py RUN0.nc RUN1.nc ... [--cache DIR] [--out FILE.md]

Each trajectory is accumulated once, with the `paper` preset's analysis options
(`polyshear.paper.steps.analysis_options`: 12 shared log-spaced radius bins, 0.5-wide
radial bins to r = 40, far field from R_i + 6) and ``FINE`` = 40 strain blocks; coarser
blockings are those blocks merged (the same windows). The sums are cached per file.

Printed (Markdown): one row per run at the default 10 blocks with its within-run errors;
the pool of all runs with its between-run (leave-one-run-out) and within-run errors; the
share of runs whose ±1σ within-run interval covers the pooled value (and the same share
against the leave-that-run-out pool, which does not contain the run itself); and, for
each blocking, the median within-run error of R*, β and far-field A₂ against the
between-run scatter of the single-run values (their sample standard deviation).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from polyshear.analysis import accumulate, ensemble
from polyshear.paper import presets, steps
from polyshear.trajectory import open_trajectory

FINE = 40  # strain blocks of the cached pass; every blocking below divides it
BLOCKINGS = (40, 20, 10, 8, 5, 4, 2)
DEFAULT_BLOCKS = 10


def options_for(attrs: dict, n_blocks: int):
    s = presets.PRESETS["paper"]
    params = dict(r_max=s.r_max, field_extent=s.field_extent, radial_bin=s.radial_bin, angular_bins=s.angular_bins,
                  field_bin=s.field_bin, size_bins=s.size_bins, window=s.window, far_offset=s.far_offset,
                  n_blocks=n_blocks)
    return steps.analysis_options(params, str(attrs["distribution"]), float(attrs["alpha"]))


def sums(path: Path, cache: Path) -> tuple[dict, dict]:
    out = cache / f"{path.stem}_fine{FINE}.npz"
    if out.exists():
        with np.load(out, allow_pickle=True) as z:
            acc = z["acc"].item()
        return acc, acc.pop("attrs")
    t0 = time.perf_counter()
    with open_trajectory(path) as ds:
        attrs = dict(ds.attrs)
        acc = accumulate(ds, options_for(attrs, FINE), num_workers=1)
    acc["wall_seconds"] = time.perf_counter() - t0
    tmp = out.with_suffix(".tmp.npz")
    np.savez(tmp, acc=np.array({**acc, "attrs": attrs}, dtype=object))
    tmp.replace(out)
    print(f"accumulated {path.name} in {acc['wall_seconds']:.0f} s", file=sys.stderr, flush=True)
    return acc, attrs


def merged(acc: dict, blocks: int) -> dict:
    """The accumulation with its FINE blocks merged into ``blocks`` consecutive ones."""
    group = FINE // blocks
    out = dict(acc)
    out["sums"] = {k: v.reshape(blocks, group, *v.shape[1:]).sum(axis=1) for k, v in acc["sums"].items()}
    out["block_windows"] = np.asarray(acc["block_windows"]).reshape(blocks, group).sum(axis=1)
    return out


def far_a2(res) -> float:
    """Count-weighted mean of the per-size far-field A₂ (one number per run)."""
    a2 = np.asarray(res["a2_far"].values, dtype=float)
    n = np.asarray(res["disk_count"].values, dtype=float)
    ok = np.isfinite(a2)
    return float(np.sum(a2[ok] * n[ok]) / np.sum(n[ok]))


def summary(res) -> dict:
    return dict(rstar=float(res["rstar"]), rstar_error=float(res["rstar_error"]), beta=float(res["beta"]),
                beta_error=float(res["beta_error"]), fraction=float(res["fraction_above_rstar_sampled"]),
                fraction_error=float(res["fraction_above_rstar_sampled_error"])
                if "fraction_above_rstar_sampled_error" in res else float("nan"))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trajectory", type=Path, nargs="+")
    p.add_argument("--cache", type=Path, default=Path("/tmp/ensemble_blocks"))
    p.add_argument("--json", type=Path, help="also write every number as JSON here")
    args = p.parse_args(argv)
    args.cache.mkdir(parents=True, exist_ok=True)
    runs = [sums(path, args.cache) for path in args.trajectory]
    runs.sort(key=lambda r: int(r[1]["seed"]))
    attrs0 = runs[0][1]
    out: dict = dict(system=f"{attrs0['distribution']} alpha={attrs0['alpha']} n={attrs0['n']}",
                     seeds=[int(a["seed"]) for _, a in runs],
                     accumulate_seconds=[float(acc.get("wall_seconds", np.nan)) for acc, _ in runs])

    opts10 = options_for(attrs0, DEFAULT_BLOCKS)
    per_run = []
    print(f"## {out['system']}: {len(runs)} runs, paper preset analysis options, {DEFAULT_BLOCKS} blocks\n")
    print("| seed | R* | β | fraction > R* | far-field ⟨A₂⟩ (×1e-3, count-weighted over sizes) |")
    print("|---|---|---|---|---|")
    for acc, attrs in runs:
        res = ensemble.results(merged(acc, DEFAULT_BLOCKS), opts10, attrs)
        row = summary(res) | dict(seed=int(attrs["seed"]), a2_far=far_a2(res))
        per_run.append(row)
        print(f"| {row['seed']} | {row['rstar']:.2f} ± {row['rstar_error']:.2f} | {row['beta']:.3f} ± "
              f"{row['beta_error']:.3f} | {100 * row['fraction']:.1f} % | {1e3 * row['a2_far']:.4f} |")
    out["per_run"] = per_run

    parts = [(merged(acc, DEFAULT_BLOCKS), attrs) for acc, attrs in runs]
    pooled = ensemble.pool(parts, opts10)
    row = dict(rstar=float(pooled["rstar"]), beta=float(pooled["beta"]),
               fraction=float(pooled["fraction_above_rstar_sampled"]))
    for name, key in (("rstar", "rstar"), ("beta", "beta"), ("fraction", "fraction_above_rstar_sampled")):
        row[f"{name}_between"] = float(pooled[f"{key}_error_between_runs"])
        within = f"{key}_error_within_run"
        row[f"{name}_within"] = float(pooled[within]) if within in pooled else float(
            pooled[f"{key}_error"]) if f"{key}_error" in pooled else float("nan")
    out["pooled"] = row
    print(f"\npooled ({len(runs)} runs): R* = {row['rstar']:.3f} ± {row['rstar_between']:.3f} between runs "
          f"(± {row['rstar_within']:.3f} within-run); β = {row['beta']:.4f} ± {row['beta_between']:.4f} "
          f"(± {row['beta_within']:.4f}); fraction > R* = {100 * row['fraction']:.2f} ± "
          f"{100 * row['fraction_between']:.2f} % between runs")

    cover = {}
    for name in ("rstar", "beta"):
        vals = np.array([r[name] for r in per_run])
        errs = np.array([r[f"{name}_error"] for r in per_run])
        if not (np.isfinite(vals).all() and np.isfinite(errs).all()):
            continue  # e.g. the bidisperse R* (absent where both sizes' far fields share a sign) and 2-point β
        loo = np.array([(vals.sum() - v) / (len(vals) - 1) for v in vals])  # mean of the others
        cover[name] = dict(pooled=float(np.mean(np.abs(vals - row[name]) <= errs)),
                           others=float(np.mean(np.abs(vals - loo) <= np.hypot(errs, np.std(vals, ddof=1)
                                                                                / np.sqrt(len(vals) - 1)))),
                           scatter=float(np.std(vals, ddof=1)), median_within=float(np.median(errs)))
    out["coverage"] = cover
    print("\n| quantity | sd of single-run values | median within-run error | share of ±1σ within-run intervals "
          "covering the pool | covering the others' mean (±σ combined) |")
    print("|---|---|---|---|---|")
    for name, c in cover.items():
        print(f"| {name} | {c['scatter']:.3f} | {c['median_within']:.3f} | {100 * c['pooled']:.0f} % "
              f"| {100 * c['others']:.0f} % |")

    print("\n| blocks | strain per block | median within-run error R* | β | far ⟨A₂⟩ (×1e-3) "
          "| sd between runs R* | β | far ⟨A₂⟩ (×1e-3) |")
    print("|---|---|---|---|---|---|---|---|")
    strain = float(np.sum(runs[0][0]["block_windows"])) * float(opts10.window)
    out["blockings"] = []
    for blocks in BLOCKINGS:
        ob = options_for(attrs0, blocks)
        rows = []
        for acc, attrs in runs:
            res = ensemble.results(merged(acc, blocks), ob, attrs)
            a2 = far_a2(res)
            # within-run error of the count-weighted far-field A₂ by the same block jackknife
            m = merged(acc, blocks)
            loo = []
            for b in range(blocks):
                drop = {**m, "sums": {k: np.delete(v, b, axis=0) for k, v in m["sums"].items()},
                        "block_windows": np.delete(m["block_windows"], b)}
                loo.append(far_a2(ensemble.results(drop, ob, attrs, errors=False)))
            loo = np.array(loo)
            a2_err = float(np.sqrt((blocks - 1) / blocks * np.sum((loo - loo.mean()) ** 2)))
            rows.append((float(res["rstar_error"]), float(res["beta_error"]), a2_err, float(res["rstar"]),
                         float(res["beta"]), a2))
        r = np.array(rows)
        if blocks == DEFAULT_BLOCKS:  # the far field's own coverage, at the default blocking
            vals, errs = r[:, 5], r[:, 2]
            cover["a2_far"] = dict(pooled=float(np.mean(np.abs(vals - vals.mean()) <= errs)),
                                   scatter=float(np.std(vals, ddof=1)), median_within=float(np.median(errs)))
        entry = dict(blocks=blocks, strain_per_block=strain / blocks,
                     median_within=dict(rstar=float(np.nanmedian(r[:, 0])), beta=float(np.median(r[:, 1])),
                                        a2_far=float(np.median(r[:, 2]))),
                     sd_between=dict(rstar=float(np.nanstd(r[:, 3], ddof=1)), beta=float(np.std(r[:, 4], ddof=1)),
                                     a2_far=float(np.std(r[:, 5], ddof=1))))
        out["blockings"].append(entry)
        mw, sd = entry["median_within"], entry["sd_between"]
        print(f"| {blocks} | {strain / blocks:.2f} | {mw['rstar']:.3f} | {mw['beta']:.4f} | {1e3 * mw['a2_far']:.3f} "
              f"| {sd['rstar']:.3f} | {sd['beta']:.4f} | {1e3 * sd['a2_far']:.3f} |", flush=True)
    c = cover["a2_far"]
    print(f"\nfar-field ⟨A₂⟩ at {DEFAULT_BLOCKS} blocks: sd of single-run values {1e3 * c['scatter']:.4f}e-3, "
          f"median within-run error {1e3 * c['median_within']:.4f}e-3, {100 * c['pooled']:.0f} % of the runs' ±1σ "
          "intervals cover the mean of the runs")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
