"""``ds.polyshear.d2min()`` with and without a ``dask.distributed`` Client (docs/performance.md).

One trajectory on disk (synthetic, N disks, F frames: only the reading and the kernel
matter, not the physics), opened lazily; wall time of ``ds.polyshear.d2min()`` alone and
under a LocalCluster Client (1 worker, 2 threads, in-process, and the same with a worker
process), interleaved round by round, medians. Issue 14 reported the Client case ~5×
slower when D²_min loaded the frames once per window.

    python benchmarks/d2min_client.py [--n 2500] [--frames 101] [--rounds 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def wall(call):
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2500)
    parser.add_argument("--frames", type=int, default=101)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    from dask.distributed import Client, LocalCluster

    import polyshear
    from polyshear import synthetic

    path = Path(tempfile.mkdtemp()) / "d2min-bench.nc"
    synthetic.synthetic_trajectory(n=args.n, n_frames=args.frames, noise=0.01, seed=1).to_netcdf(path)
    ds = polyshear.open_trajectory(path)
    ds.polyshear.d2min()  # compile and warm the file cache before timing
    setups = {
        "no client": None,
        "Client, 1 worker x 2 threads, in-process": dict(n_workers=1, threads_per_worker=2, processes=False),
        "Client, 1 worker process x 2 threads": dict(n_workers=1, threads_per_worker=2, processes=True),
    }
    times = {name: [] for name in setups}
    for _ in range(args.rounds):
        for name, cluster in setups.items():
            if cluster is None:
                times[name].append(wall(ds.polyshear.d2min))
                continue
            with LocalCluster(dashboard_address=None, **cluster) as lc, Client(lc):
                ds.polyshear.d2min()  # the worker's first call (imports, compile cache)
                times[name].append(wall(ds.polyshear.d2min))
    base = statistics.median(times["no client"])
    print(f"N = {args.n}, {args.frames} frames ({args.frames - 1} windows), median of {args.rounds}")
    print("| setup | d2min() wall (s) | / no client |")
    print("|---|---|---|")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"| {name} | {m:.2f} | {m / base:.2f} |")


if __name__ == "__main__":
    main()
