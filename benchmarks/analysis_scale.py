"""Peak memory and per-particle cost of ``python -m polyshear analyze`` at N = 2500 and 160 000.

    python benchmarks/analysis_scale.py [--sizes 2500 160000] [--frames 6 26] [--workers 2]

For every N a synthetic trajectory (`polyshear.synthetic`: random disks at φ = 0.93 under
exact affine shear plus noise; the same pair density as a packing) is written to a
temporary folder, chunked and compressed as `polyshear.trajectory` writes them (zlib 1,
shuffle, a chunk of frames), for two frame counts. Each is analysed by the command line in
a fresh process; the table gives that process's peak RSS and CPU time, and the cost per
disk and window from the difference of the two frame counts (which removes start-up,
compilation-cache loading and the results' fits). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

WRAPPER = r'''
import json, resource, subprocess, sys
run = subprocess.run(sys.argv[1:], capture_output=True, text=True)
use = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps(dict(rc=run.returncode, err=run.stderr[-2000:], rss_kib=use.ru_maxrss,
                      cpu=use.ru_utime + use.ru_stime)))
'''


def make(path: Path, n: int, n_frames: int) -> None:
    from polyshear.synthetic import synthetic_trajectory

    ds = synthetic_trajectory(n=n, n_frames=n_frames, noise=0.05, seed=5)
    chunk = (min(n_frames, 100), n, 2)
    enc = {v: dict(zlib=True, complevel=1, shuffle=True, chunksizes=chunk) for v in ("position", "image")}
    ds.to_netcdf(path, encoding=enc)


def analyze(path: Path, out: Path, workers: int | None) -> dict:
    cmd = [sys.executable, "-m", "polyshear", "analyze", str(path), "--out", str(out), "--no-progress"]
    if workers:
        cmd += ["--workers", str(workers)]
    res = json.loads(subprocess.run([sys.executable, "-c", WRAPPER, *cmd], capture_output=True, text=True,
                                    check=True).stdout)
    if res["rc"]:
        raise SystemExit(res["err"])
    return res


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[2500, 160_000])
    p.add_argument("--frames", type=int, nargs=2, default=[6, 26], help="two frame counts (windows + 1)")
    p.add_argument("--workers", type=int, default=None, help="dask threads (default: analyze's default)")
    args = p.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="polyshear-scale-") as tmp:
        for n in args.sizes:
            runs = []
            for f in args.frames:
                path = Path(tmp) / f"n{n}_f{f}.nc"
                make(path, n, f)
                runs.append(analyze(path, Path(tmp) / f"res_{n}_{f}.nc", args.workers))
                print(f"N = {n}, {f} frames: {json.dumps({k: v for k, v in runs[-1].items() if k != 'err'})}",
                      file=sys.stderr)
                path.unlink()
            (f0, f1), (r0, r1) = args.frames, runs
            per = (r1["cpu"] - r0["cpu"]) / ((f1 - f0) * n)
            rows.append((n, f0, f1, r0, r1, per))
    base = rows[0][5]
    print(f"analyze of synthetic trajectories (python -m polyshear analyze, workers: {args.workers or 'default'}); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    print("| N | frames | peak RSS MiB | CPU s | CPU µs per disk and window (difference of the two) | vs first N |")
    print("|---|---|---|---|---|---|")
    for n, f0, f1, r0, r1, per in rows:
        print(f"| {n} | {f0} / {f1} | {r0['rss_kib'] / 1024:.0f} / {r1['rss_kib'] / 1024:.0f} | "
              f"{r0['cpu']:.1f} / {r1['cpu']:.1f} | {per * 1e6:.1f} | {per / base:.2f}x |")


if __name__ == "__main__":
    main()
