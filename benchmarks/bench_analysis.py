"""Analysis benchmark: fused Numba pair binning versus the freud baseline, dask scaling,
memory and wall time of a paper-scale ``analyze``.

    python benchmarks/bench_analysis.py            # everything (several minutes)
    python benchmarks/bench_analysis.py --quick    # skip the 2000-frame runs

1. One frame, N = 2500, α = 10, φ = 0.93 (random positions in the box, random
   displacements), Lees–Edwards offset 0.37 L. Baseline (DESIGN §4): freud AABBQuery
   with r_max = 40 and three weighted numpy.histogram2d (count, v_x, v_y) on an 80 × 80
   grid over ±40 — the (x, y) field with every disk as a reference. polyshear does the
   same job (one reference class = all disks, Cartesian grid ±40, 80 × 80), then the
   same job with the polar (r, θ) grid for the A₂ fit fused into the pass, and the
   configuration `analyze` uses (10 radius bins + 2 named ranges, Cartesian ±20). Both on one core,
   medians of repeated runs in this process; the pair counts are checked equal (to
   freud's float32 rounding at r_max).
2. `accumulate` over a 60-frame trajectory with 1 and 2 dask threads.
3. A 2000-frame × 2500-disk synthetic trajectory written to a temporary folder and
   analysed by ``python -m polyshear analyze`` in a subprocess: wall time and peak RSS.

freud is a benchmark-only dependency (pip install freud-analysis), never a runtime one.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from polyshear import sizes
from polyshear.analysis import fields
from polyshear.analysis.pipeline import AnalysisOptions, accumulate
from polyshear.synthetic import synthetic_trajectory

N, ALPHA, PHI, R_MAX = 2500, 10.0, 0.93, 40.0


def paper_frame(seed=0):
    rng = np.random.default_rng(seed)
    radius = sizes.sample(N, "exponential", ALPHA, rng)
    L = math.sqrt(np.pi * np.sum(radius**2) / PHI)
    return rng.random((N, 2)) * L, rng.normal(scale=0.05, size=(N, 2)), radius, L


def median_time(fn, repeat):
    fn()  # warm-up (compilation, caches)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def freud_baseline(pos, disp, L, shift):
    import freud

    freud.parallel.set_num_threads(1)  # one core, like the Numba kernel
    box = freud.box.Box(Lx=L, Ly=L, xy=shift / L, is2D=True)
    pts = np.zeros((pos.shape[0], 3))
    pts[:, :2] = pos - L / 2
    pts = box.wrap(pts)
    edges = np.linspace(-R_MAX, R_MAX, 81)

    def run():
        nl = freud.locality.AABBQuery(box, pts).query(pts, dict(r_max=R_MAX, exclude_ii=True)).toNeighborList()
        d = box.wrap(pts[nl.point_indices] - pts[nl.query_point_indices])
        v = disp[nl.point_indices]
        count, _, _ = np.histogram2d(d[:, 0], d[:, 1], bins=[edges, edges])
        sx, _, _ = np.histogram2d(d[:, 0], d[:, 1], bins=[edges, edges], weights=v[:, 0])
        sy, _, _ = np.histogram2d(d[:, 0], d[:, 1], bins=[edges, edges], weights=v[:, 1])
        return count, sx, sy

    return run


def table(rows, header):
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths))
    print(line)
    print("-" * len(line))
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)))
    print()


def bench_frame(repeat):
    pos, disp, radius, L = paper_frame()
    shift = 0.37 * L
    rows = []
    t_freud, (count, _, _) = median_time(freud_baseline(pos, disp, L, shift), max(1, repeat // 3))
    pairs = int(count.sum())
    rows.append(["freud AABBQuery + 3 histogram2d (x,y field, all refs)", f"{t_freud * 1e3:.0f}", pairs,
                 f"{pairs / t_freud / 1e6:.1f}", "1.0"])
    everyone = fields.reference_classes(radius, [(0.0, radius.max())])
    grid = fields.FieldGrid(r_max=R_MAX, xy_extent=R_MAX, n_xy=80)
    t_same, sums = median_time(lambda: fields.bin_pairs(pos, disp, L, [shift], everyone, grid), repeat)
    ours = int(sums["xy"][..., 0].sum())
    # freud works in float32: pairs within ~1e-5 of r_max may fall on either side
    assert abs(ours - pairs) <= 1e-5 * pairs, f"pair counts differ: polyshear {ours}, freud {pairs}"
    rows.append(["polyshear fused kernel, same job (+ polar r,theta grid)", f"{t_same * 1e3:.1f}", ours,
                 f"{ours / t_same / 1e6:.1f}", f"{t_freud / t_same:.0f}"])
    cartesian = fields.FieldGrid(r_max=R_MAX, xy_extent=R_MAX, n_xy=80, polar=False)
    t_cart, sums = median_time(lambda: fields.bin_pairs(pos, disp, L, [shift], everyone, cartesian), repeat)
    rows.insert(1, ["polyshear kernel, same job (Cartesian grid only)", f"{t_cart * 1e3:.1f}",
                    int(sums["xy"][..., 0].sum()), f"{pairs / t_cart / 1e6:.1f}", f"{t_freud / t_cart:.0f}"])
    edges = np.geomspace(radius.min(), radius.max(), 11)
    paper = fields.reference_classes(radius, [(0.80, 0.84), (2.0, 2.8)], edges)
    t_paper, sums = median_time(lambda: fields.bin_pairs(pos, disp, L, [shift], paper, fields.FieldGrid()), repeat)
    contrib = int(sums["polar"][..., 0].sum())
    rows.append(["polyshear, analyze's classes (10 bins + 2 ranges)", f"{t_paper * 1e3:.1f}", contrib,
                 f"{contrib / t_paper / 1e6:.1f}", f"{t_freud / t_paper:.0f}"])
    print(f"One frame: N = {N}, alpha = {ALPHA:g}, L = {L:.2f}, r_max = {R_MAX:g}, LE offset {shift:.1f}, one core")
    table(rows, ["method", "ms/frame", "pairs binned", "Mpairs/s/core", "speed-up"])


def bench_workers(n_frames=61):
    ds = synthetic_trajectory(n=N, n_frames=n_frames, alpha=ALPHA, noise=0.05, seed=1)
    opts = AnalysisOptions(n_blocks=6, chunk_windows=5)
    rows = []
    base = None
    for workers in (1, 2):
        t, _ = median_time(lambda: accumulate(ds, opts, num_workers=workers), 2)
        base = base or t
        rows.append([workers, f"{t:.2f}", f"{t / (n_frames - 1) * 1e3:.0f}", f"{base / t:.2f}"])
    print(f"accumulate (all analyses) over {n_frames - 1} windows, N = {N}, chunks of 5 windows")
    table(rows, ["dask threads", "seconds", "ms/window", "speed-up"])


def bench_full(n_frames=2001, workers=None):
    with tempfile.TemporaryDirectory(prefix="polyshear-bench-") as tmp:
        path = Path(tmp) / "traj.nc"
        t = time.perf_counter()
        ds = synthetic_trajectory(n=N, n_frames=n_frames, alpha=ALPHA, noise=0.05, a2=-0.02, n_sources=5, seed=2)
        enc = {v: {"chunksizes": (50, N, 2)} for v in ("position", "image")}
        ds.to_netcdf(path, encoding=enc)
        del ds
        made = time.perf_counter() - t
        out = Path(tmp) / "results.nc"
        cmd = [sys.executable, "-m", "polyshear", "analyze", str(path), "--out", str(out), "--no-progress"]
        if workers:
            cmd += ["--workers", str(workers)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        t = time.perf_counter()
        run = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t
        rss_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        if run.returncode:
            raise SystemExit(run.stderr)
        size = path.stat().st_size / 2**20
    print(f"Full analyze of a {n_frames}-frame x {N}-disk synthetic trajectory ({size:.0f} MiB, made in {made:.0f} s)")
    note = "" if rss_kb > before else " (a larger earlier child set the maximum)"
    table([[workers or "dask default", f"{wall:.1f}", f"{wall / (n_frames - 1) * 1e3:.1f}", f"{rss_kb / 1024:.0f}{note}"]],
          ["threads", "wall s", "ms/window", "peak RSS MiB"])
    print(run.stderr.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="skip the 2000-frame analyze")
    p.add_argument("--frame-only", action="store_true", help="only the one-frame comparison with freud")
    p.add_argument("--repeat", type=int, default=7)
    args = p.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    bench_frame(args.repeat)
    if args.frame_only:
        return
    bench_workers()
    if not args.quick:
        bench_full()


if __name__ == "__main__":
    main()
