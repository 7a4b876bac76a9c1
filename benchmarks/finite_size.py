"""β, R* and the fraction above R* against N, as ensembles, with the cost of each run
(docs/statistics.md, "Finite size").

    python benchmarks/finite_size.py RUN.nc ... [--cache DIR] [--json FILE] [--write-docs]

The trajectories are grouped by system and N (distribution, α, n). Each is accumulated
once with the `paper` preset's analysis options and 40 strain blocks (cached per file,
`ensemble_blocks.sums`); a group is pooled at the default 10 blocks, with between-run
errors (leave-one-run-out jackknife) from 3 runs up and the within-run error beside them.
Cost per run: the simulation's wall time from ``<stem>.time.json`` beside the trajectory
(written by whatever ran it; the load average at its end is printed with it) and the
accumulation's wall time from the cache. Larger N are meant to be run over a shorter
strain, N × strain held equal, so that each run holds the same number of disk-windows.

The runs of docs/statistics.md, per seed S (the time file is what ``simulate`` does not write):

    python -m polyshear simulate --alpha 10 --n 5000 --strain 5.1 --seed S --out a10_n5000_sS.nc
    python -m polyshear simulate --alpha 10 --n 10000 --strain 1.45 --seed S --out a10_n10000_sS.nc
    python -m polyshear simulate --distribution bidisperse --n 2500 --strain 10 --seed S --out bi_n2500_sS.nc
    (and bidisperse at --n 5000 --strain 5.1, --n 10000 --strain 1.45)

``--write-docs`` replaces the block between ``<!-- finite_size:table -->`` markers in
docs/statistics.md with the table just printed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from ensemble_blocks import DEFAULT_BLOCKS, merged, options_for, summary, sums

from polyshear.analysis import ensemble

DOCS = Path(__file__).resolve().parent.parent / "docs" / "statistics.md"
MARK = ("<!-- finite_size:table -->", "<!-- /finite_size:table -->")


def group_key(attrs: dict) -> tuple:
    dist = str(attrs["distribution"])
    alpha = float(attrs["alpha"]) if dist == "exponential" else 0.0
    return dist, alpha, int(attrs["n"])


def label(key: tuple) -> str:
    dist, alpha, _ = key
    return "bidisperse" if dist == "bidisperse" else f"α = {alpha:g}"


def sim_seconds(path: Path) -> tuple[float, str]:
    timing = path.with_suffix(".time.json")
    if not timing.exists():
        return math.nan, ""
    record = json.loads(timing.read_text())
    return float(record["simulate_seconds"]), str(record.get("load", ""))


def pooled_row(runs: list[tuple[dict, dict]], paths: list[Path]) -> dict:
    attrs0 = runs[0][1]
    opts = options_for(attrs0, DEFAULT_BLOCKS)
    parts = [(merged(acc, DEFAULT_BLOCKS), attrs) for acc, attrs in runs]
    singles = [summary(ensemble.results(part, opts, attrs)) for part, attrs in parts]
    pooled = ensemble.pool(parts, opts)
    row = dict(n_runs=len(runs), n=int(attrs0["n"]), box=float(attrs0["box_length"]),
               strain=float(attrs0["strain"]) - float(attrs0["transient"]),
               seeds=[int(a["seed"]) for _, a in runs])
    for name, key in (("rstar", "rstar"), ("beta", "beta"), ("fraction", "fraction_above_rstar_sampled")):
        row[name] = float(pooled[key])
        between = f"{key}_error_between_runs"
        row[f"{name}_between"] = float(pooled[between]) if between in pooled else math.nan
        within = f"{key}_error_within_run"
        fit_error = f"{key}_error"  # β's within-run error is its fit's (no blocking)
        row[f"{name}_within"] = float(pooled[within]) if within in pooled else \
            float(pooled[fit_error]) if fit_error in pooled else math.nan
        values = np.array([s[name] for s in singles])
        values = values[np.isfinite(values)]  # a run may have no R* (its far field keeps one sign)
        row[f"{name}_single_sd"] = float(np.std(values, ddof=1)) if values.size > 1 else math.nan
    # far-field ⟨A₂⟩ of the smallest and the largest size bin (the bidisperse system has no R*)
    a2 = np.asarray(pooled["a2_far"].values, dtype=float)
    a2_between = np.asarray(pooled["a2_far_error_between_runs"].values, dtype=float) \
        if "a2_far_error_between_runs" in pooled else np.full_like(a2, math.nan)
    a2_within = np.asarray(pooled["a2_far_error_within_run"].values, dtype=float) \
        if "a2_far_error_within_run" in pooled else np.asarray(pooled["a2_far_error"].values, dtype=float)
    filled = np.flatnonzero(np.isfinite(a2))
    for name, b in (("a2_small", filled[0]), ("a2_large", filled[-1])):
        row[name], row[f"{name}_between"], row[f"{name}_within"] = float(a2[b]), float(a2_between[b]), \
            float(a2_within[b])
        row[f"{name}_radius"] = float(pooled["radius_mean"].values[b])
    row["single"] = singles
    timings = [sim_seconds(p) for p in paths]
    row["simulate_seconds"] = [t for t, _ in timings]
    row["loads"] = [load for _, load in timings]
    row["accumulate_seconds"] = [float(acc.get("wall_seconds", math.nan)) for acc, _ in runs]
    return row


def _pm(value: float, between: float, within: float, scale: float = 1.0, digits: int = 2, runs: int = 3) -> str:
    if not math.isfinite(value):
        return "none"  # e.g. R* when the far field keeps one sign over the sizes
    why = "< 3 runs" if runs < 3 else "absent from a leave-one-run-out pool"
    b = f"{scale * between:.{digits}f}" if math.isfinite(between) else f"no between-run error ({why})"
    w = f" ({scale * within:.{digits}f})" if math.isfinite(within) else ""
    return f"{scale * value:.{digits}f} ± {b}{w}"


def _minutes(value: float) -> str:
    return f"{value:.1f}" if math.isfinite(value) else "not recorded"


def a2_cells(key: tuple, r: dict) -> str:
    """The far field of both sizes for the bidisperse system (its R* does not exist when both
    are negative); for the broad distributions the extreme bins hold a handful of disks."""
    if key[0] != "bidisperse":
        return "— | —"
    return " | ".join(_pm(r[name], r[f"{name}_between"], r[f"{name}_within"], 1e5, runs=r["n_runs"])
                      for name in ("a2_small", "a2_large"))


def table(rows: list[tuple[tuple, dict]]) -> str:
    lines = [("| system | N | L/⟨R⟩ | runs | analysed strain per run | β | R* | fraction > R* (%) "
              "| far ⟨A₂⟩ small disks (×10⁻⁵) | far ⟨A₂⟩ large disks (×10⁻⁵) "
              "| simulate (min per run) | accumulate (min per run) |"),
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, r in rows:
        sim = np.nanmedian(r["simulate_seconds"]) / 60 if np.isfinite(r["simulate_seconds"]).any() else math.nan
        acc = np.nanmedian(r["accumulate_seconds"]) / 60
        lines.append(f"| {label(key)} | {r['n']} | {r['box']:.1f} | {r['n_runs']} | {r['strain']:.2f} "
                     f"| {_pm(r['beta'], r['beta_between'], r['beta_within'], digits=4, runs=r['n_runs'])} "
                     f"| {_pm(r['rstar'], r['rstar_between'], r['rstar_within'], runs=r['n_runs'])} "
                     f"| {_pm(r['fraction'], r['fraction_between'], r['fraction_within'], 100, 1, r['n_runs'])} "
                     f"| {a2_cells(key, r)} "
                     f"| {_minutes(sim)} | {_minutes(acc)} |")
    lines.append("")
    lines.append("Each entry: pooled value ± between-run error (leave-one-run-out jackknife over the runs) "
                 "(within-run error of the pool, block jackknife, in brackets). Wall times are medians over "
                 "the group's runs, one process each, two at a time on the 2 cores.")
    return "\n".join(lines)


def write_docs(text_table: str) -> None:
    text = DOCS.read_text()
    a, b = text.find(MARK[0]), text.find(MARK[1])
    if a < 0 or b < a:
        raise SystemExit(f"no {MARK[0]} ... {MARK[1]} block in {DOCS}")
    DOCS.write_text(text[:a + len(MARK[0])] + "\n" + text_table + "\n" + text[b:])
    print(f"(table written to {DOCS})", file=sys.stderr)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trajectory", type=Path, nargs="+")
    p.add_argument("--cache", type=Path, default=Path("/tmp/ensemble_blocks"))
    p.add_argument("--json", type=Path, help="also write every number as JSON here")
    p.add_argument("--write-docs", action="store_true", help="replace the table's block in docs/statistics.md")
    args = p.parse_args(argv)
    args.cache.mkdir(parents=True, exist_ok=True)
    groups: dict[tuple, list] = {}
    for path in args.trajectory:
        acc, attrs = sums(path, args.cache)
        groups.setdefault(group_key(attrs), []).append((acc, attrs, path))
    rows = []
    for key in sorted(groups):
        members = sorted(groups[key], key=lambda m: int(m[1]["seed"]))
        seeds = [int(a["seed"]) for _, a, _ in members]
        if len(set(seeds)) != len(seeds):
            raise SystemExit(f"{label(key)} N = {key[2]}: a seed appears twice ({seeds})")
        rows.append((key, pooled_row([(acc, attrs) for acc, attrs, _ in members], [m[2] for m in members])))
    text = table(rows)
    print(text)
    if args.json:
        args.json.write_text(json.dumps([dict(system=label(k), **r) for k, r in rows], indent=1))
    if args.write_docs:
        write_docs(text)


if __name__ == "__main__":
    main()
