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
2. `accumulate` over a 60-frame trajectory with 1 and 2 dask threads, in memory and read
   lazily from a NetCDF file, beside the machine's own ceiling measured in the same run:
   a GIL-free Numba loop split into the same number of equal tasks. On a shared machine
   other people's processes take cores, so the ceiling, not 2, is what the pipeline's
   speed-up is to be judged against.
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

import numba
import numpy as np

from polyshear import sizes
from polyshear.analysis import fields
from polyshear.analysis.pipeline import AnalysisOptions, accumulate
from polyshear.synthetic import synthetic_trajectory
from polyshear.trajectory import open_trajectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from host import cpu_name  # noqa: E402

N, ALPHA, PHI, R_MAX = 2500, 10.0, 0.93, 40.0

# Recorded on this machine before the flat-accumulator kernel (commit af77e5e, loaded,
# freud 4.3 s/frame that run): printed beside this run's numbers for comparison.
EARLIER = [
    ["freud AABBQuery + 3 histogram2d (x,y field, all refs)", "4339", "2976827", "0.7", "1.0"],
    ["polyshear kernel, same job (Cartesian grid only)", "25.5", "2976828", "116.9", "170"],
    ["polyshear fused kernel, same job (+ polar r,theta grid)", "49.9", "2976828", "59.6", "87"],
    ["polyshear, analyze's classes (10 bins + 2 ranges)", "42.2", "3214114", "76.1", "103"],
]
EARLIER_WORKERS = "accumulate over 60 windows: 1 thread 3.48 s, 2 threads 2.96 s (1.18x)"


def paper_frame(seed=0):
    rng = np.random.default_rng(seed)
    radius = sizes.sample(N, "exponential", ALPHA, rng)
    L = math.sqrt(np.pi * np.sum(radius**2) / PHI)
    return rng.random((N, 2)) * L, rng.normal(scale=0.05, size=(N, 2)), radius, L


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


def reach_grid(r_max):
    """analyze's default grid cut at ``r_max``: the same bins (width 1), the Cartesian field whole."""
    default = fields.FieldGrid()
    return fields.FieldGrid(r_max=r_max, n_r=max(1, round(default.n_r * r_max / default.r_max)),
                            xy_extent=min(default.xy_extent, r_max), n_xy=default.n_xy)


def bench_frame(repeat, rounds, reaches=()):
    """freud and the polyshear variants timed in interleaved rounds (a changing machine
    load then hits all alike); speed-ups are ratios of medians, and their spread over
    the rounds (freud's time of the round over the variant's median in that round)."""
    pos, disp, radius, L = paper_frame()
    shift = 0.37 * L
    everyone = fields.reference_classes(radius, [(0.0, radius.max())])
    edges = np.geomspace(radius.min(), radius.max(), 11)
    paper = fields.reference_classes(radius, [(0.80, 0.84), (2.0, 2.8)], edges)
    grid = fields.FieldGrid(r_max=R_MAX, xy_extent=R_MAX, n_xy=80)
    cartesian = fields.FieldGrid(r_max=R_MAX, xy_extent=R_MAX, n_xy=80, polar=False)
    variants = {
        "polyshear kernel, same job (Cartesian grid only)": (lambda: fields.bin_pairs(pos, disp, L, [shift], everyone, cartesian), "xy"),
        "polyshear fused kernel, same job (+ polar r,theta grid)": (lambda: fields.bin_pairs(pos, disp, L, [shift], everyone, grid), "xy"),
        "polyshear, analyze's classes (10 bins + 2 ranges)": (lambda: fields.bin_pairs(pos, disp, L, [shift], paper, fields.FieldGrid()), "polar"),
    }
    reach_names = [f"analyze's classes, r_max = {r:g}" for r in reaches]
    for name, r in zip(reach_names, reaches):
        variants[name] = (lambda g=reach_grid(r): fields.bin_pairs(pos, disp, L, [shift], paper, g), "polar")
    freud_run = freud_baseline(pos, disp, L, shift)
    count, _, _ = freud_run()  # warm-up
    pairs = int(count.sum())
    binned = {}
    for name, (fn, key) in variants.items():
        binned[name] = int(fn()[key][..., 0].sum())  # warm-up (compilation)
    ours = binned["polyshear fused kernel, same job (+ polar r,theta grid)"]
    # freud works in float32: pairs within ~1e-5 of r_max may fall on either side
    assert abs(ours - pairs) <= 1e-5 * pairs, f"pair counts differ: polyshear {ours}, freud {pairs}"
    t_freud = []
    t_ours = {name: [[] for _ in range(rounds)] for name in variants}
    for k in range(rounds):
        t = time.perf_counter()
        freud_run()
        t_freud.append(time.perf_counter() - t)
        for _ in range(repeat):
            for name, (fn, _) in variants.items():
                t = time.perf_counter()
                fn()
                t_ours[name][k].append(time.perf_counter() - t)
    tf = float(np.median(t_freud))
    rows = [["freud AABBQuery + 3 histogram2d (x,y field, all refs)", f"{tf * 1e3:.0f}", pairs,
             f"{pairs / tf / 1e6:.1f}", "1.0", f"{min(t_freud) * 1e3:.0f}-{max(t_freud) * 1e3:.0f} ms"]]
    for name in variants:
        if name in reach_names:
            continue
        t = float(np.median(np.concatenate(t_ours[name])))
        per_round = [t_freud[k] / np.median(t_ours[name][k]) for k in range(rounds)]
        rows.append([name, f"{t * 1e3:.1f}", binned[name], f"{binned[name] / t / 1e6:.1f}", f"{tf / t:.0f}",
                     f"{min(per_round):.0f}-{max(per_round):.0f}"])
    header = ["method", "ms/frame", "pairs binned", "Mpairs/s/core", "speed-up"]
    print("Earlier (recorded, not measured in this run):")
    table(EARLIER, header)
    print(f"This run: one frame, N = {N}, alpha = {ALPHA:g}, L = {L:.2f}, r_max = {R_MAX:g}, LE offset {shift:.1f}, "
          f"one core; {rounds} rounds of freud x1 + each polyshear variant x{repeat}, medians; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores of {cpu_name()}")
    table(rows, header + ["range over rounds"])
    if reaches:
        full = "polyshear, analyze's classes (10 bins + 2 ranges)"
        t_full = float(np.median(np.concatenate(t_ours[full])))
        rows = [[f"analyze's classes, r_max = {fields.FieldGrid().r_max:g}", f"{t_full * 1e3:.1f}", binned[full], "1.00",
                 "1.00"]]
        for name in reach_names:
            t = float(np.median(np.concatenate(t_ours[name])))
            per_round = [np.median(t_ours[name][k]) / np.median(t_ours[full][k]) for k in range(rounds)]
            rows.append([name, f"{t * 1e3:.1f}", binned[name], f"{binned[name] / binned[full]:.2f}",
                         f"{t / t_full:.2f} ({min(per_round):.2f}-{max(per_round):.2f})"])
        print("A shorter reach (the trade study's r_max knob), same frame and rounds; pairs and time "
              "relative to r_max = 40 (range: per-round ratios of medians):")
        table(rows, ["method", "ms/frame", "pairs binned", "pairs / r_max 40", "time / r_max 40"])


@numba.njit(nogil=True, cache=True)
def _spin(n):
    """GIL-free busy loop: what two threads can get on this machine right now."""
    acc = 0.0
    for i in range(n):
        acc += math.sqrt(i + acc * 1e-9)
    return acc


def parallel_ceiling(tasks, workers, n=20_000_000):
    from concurrent.futures import ThreadPoolExecutor

    _spin(10)
    with ThreadPoolExecutor(workers) as pool:
        t = time.perf_counter()
        list(pool.map(_spin, [n] * tasks))
        return time.perf_counter() - t


def bench_workers(n_frames=61, repeat=3):
    ds = synthetic_trajectory(n=N, n_frames=n_frames, alpha=ALPHA, noise=0.05, seed=1)
    opts = AnalysisOptions(n_blocks=6, chunk_windows=5)
    n_tasks = 12  # chunks of this plan
    with tempfile.TemporaryDirectory(prefix="polyshear-bench-") as tmp:
        path = Path(tmp) / "traj.nc"
        ds.to_netcdf(path, encoding={v: {"chunksizes": (5, N, 2)} for v in ("position", "image")})
        lazy = open_trajectory(path, chunks={"frame": 5})
        jobs = {"accumulate, in memory": lambda w: accumulate(ds, opts, num_workers=w),
                "accumulate, lazy from NetCDF": lambda w: accumulate(lazy, opts, num_workers=w),
                "ceiling: GIL-free loop, same task count": lambda w: parallel_ceiling(n_tasks, w)}
        times = {(name, w): [] for name in jobs for w in (1, 2)}
        for name, fn in jobs.items():
            fn(1)  # warm-up
        for _ in range(repeat):  # interleaved, so that the load of the machine hits all alike
            for name, fn in jobs.items():
                for w in (1, 2):
                    t = time.perf_counter()
                    fn(w)
                    times[name, w].append(time.perf_counter() - t)
        lazy.close()
    med = {k: float(np.median(v)) for k, v in times.items()}
    ceiling = med["ceiling: GIL-free loop, same task count", 1] / med["ceiling: GIL-free loop, same task count", 2]
    rows = []
    for name in jobs:
        t1, t2 = med[name, 1], med[name, 2]
        speed = t1 / t2
        rows.append([name, f"{t1:.2f}", f"{t2:.2f}", f"{speed:.2f}", f"{speed / ceiling:.2f}"])
    print(f"1 vs 2 dask threads: accumulate (all analyses) over {n_frames - 1} windows, N = {N}, "
          f"{n_tasks} chunks of 5 windows; medians of {repeat}; load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    table(rows, ["job", "1 thread s", "2 threads s", "speed-up", "of ceiling"])
    print(f"earlier: {EARLIER_WORKERS}, no ceiling measured")
    print()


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
    p.add_argument("--repeat", type=int, default=5, help="polyshear runs per round")
    p.add_argument("--rounds", type=int, default=5, help="freud runs (one per round)")
    p.add_argument("--reaches", type=float, nargs="*", default=(),
                   help="also analyze's classes at these r_max (the trade study's knob), in the same rounds")
    args = p.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    bench_frame(args.repeat, args.rounds, tuple(args.reaches))
    if args.frame_only:
        return
    bench_workers()
    if not args.quick:
        bench_full()


if __name__ == "__main__":
    main()
