"""Wall time of one ensemble job (the paper pipeline's ``numbers``) on a local dask cluster
of 1 and of 2 worker processes, side by side (docs/statistics.md, "Cost").

    python benchmarks/ensemble_workers.py [--rounds 2] [--set KEY=VALUE ...]

Each round runs the same job into a fresh folder once per worker count (the order
alternating between rounds), every step computed; printed: the wall times and the
speed-up (1-worker time ÷ 2-worker time) per round and its median.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import tempfile
import time
from pathlib import Path

DEFAULT = ["n=400", "n_bidisperse=496", "strain=1.2", "transient=0.2", "r_max=10", "field_extent=5", "seeds=3",
           "jamming_n=128"]


def one(workers: int, overrides: list[str]) -> float:
    from distributed import Client, LocalCluster

    from polyshear.paper import catalog, make, presets
    from polyshear.paper.paths import Layout

    settings = presets.resolve("quick", overrides)
    with tempfile.TemporaryDirectory(prefix="polyshear-workers-") as tmp, \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                         silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        start = time.perf_counter()
        make.make(settings, catalog.select(["numbers"]), Layout(Path(tmp)), client=client, progress=False)
        return time.perf_counter() - start


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--set", dest="overrides", action="append", default=None)
    args = p.parse_args(argv)
    overrides = args.overrides or DEFAULT
    print(f"job: numbers, quick preset with {' '.join(overrides)}\n")
    print("| round | 1 worker (s) | 2 workers (s) | speed-up |")
    print("|---|---|---|---|")
    ups = []
    for r in range(args.rounds):
        order = (1, 2) if r % 2 == 0 else (2, 1)
        t = {w: one(w, overrides) for w in order}
        ups.append(t[1] / t[2])
        print(f"| {r} | {t[1]:.1f} | {t[2]:.1f} | {ups[-1]:.2f}× |", flush=True)
    print(f"\nmedian speed-up 1 → 2 workers: {statistics.median(ups):.2f}×")


if __name__ == "__main__":
    main()
