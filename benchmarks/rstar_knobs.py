"""How R*, β and the fraction above R* move with the analysis knobs (docs/statistics.md).

    python benchmarks/rstar_knobs.py TRAJ.nc [--cache DIR]

One `accumulate` pass per radius binning (6, 8, 10, 12, 16, 20 log-spaced bins), each
with 40 strain blocks; 4, 5, 8, 10 and 20 blocks are those merged (the same windows, the
same blocks the pipeline would cut). Every estimator of R* in `polyshear.analysis.fits`
is evaluated on each (bins, blocks) cell under both fit weightings of R* and β
(`polyshear.analysis.ensemble.results`: "jackknife-errors", polyshear ≤ 0.3, and "counts")
and printed as a Markdown table; a last block does the same at 40 bins.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from polyshear.analysis import AnalysisOptions, accumulate, ensemble
from polyshear.trajectory import open_trajectory

BINS = (6, 8, 10, 12, 16, 20)
BLOCKS = (4, 5, 8, 10, 20)
FINE = 40  # strain blocks of the cached pass; 4, 5, 8, 10, 20 divide it
FINE_BINS = 40  # the finest binning shown


def sums(path: Path, bins: int, cache: Path) -> dict:
    out = cache / f"{path.stem}_bins{bins}.npz"
    if out.exists():
        with np.load(out, allow_pickle=True) as z:
            return z["acc"].item()
    with open_trajectory(path) as ds:
        acc = accumulate(ds, AnalysisOptions(radius_bins=bins, n_blocks=FINE, chunk_windows=10), num_workers=1)
        acc["attrs"] = dict(ds.attrs)
    np.savez(out, acc=np.array(acc, dtype=object))
    return acc


def merged(acc: dict, blocks: int) -> dict:
    """The accumulation with its FINE blocks merged into ``blocks`` consecutive ones."""
    group = FINE // blocks
    out = dict(acc)
    out["sums"] = {k: v.reshape(blocks, group, *v.shape[1:]).sum(axis=1) for k, v in acc["sums"].items()}
    out["block_windows"] = acc["block_windows"].reshape(blocks, group).sum(axis=1)
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trajectory", type=Path)
    p.add_argument("--cache", type=Path, default=Path("/tmp/rstar_knobs"))
    args = p.parse_args(argv)
    args.cache.mkdir(parents=True, exist_ok=True)
    print("| bins | blocks | R* old (1/jackknife-error weights) | R* new (count weights) | β old | β new "
          "| fraction > R* old | new |")
    print("|---|---|---|---|---|---|---|---|")
    for bins in (*BINS, FINE_BINS):
        acc = sums(args.trajectory, bins, args.cache)
        for blocks in BLOCKS:
            opts = AnalysisOptions(radius_bins=bins, n_blocks=blocks)
            cells = []
            for weights in ensemble.WEIGHTS[::-1]:
                res = ensemble.results(merged(acc, blocks), opts, acc["attrs"], weights=weights)
                cells.append((float(res["rstar"]), float(res["rstar_error"]), float(res["beta"]),
                              float(res["beta_error"]), float(res["fraction_above_rstar_sampled"])))
            (r0, e0, b0, be0, f0), (r1, e1, b1, be1, f1) = cells
            print(f"| {bins} | {blocks} | {r0:.2f} ± {e0:.2f} | {r1:.2f} ± {e1:.2f} | {b0:.3f} ± {be0:.3f} "
                  f"| {b1:.3f} ± {be1:.3f} | {100 * f0:.1f} % | {100 * f1:.1f} % |", flush=True)

if __name__ == "__main__":
    main()
