"""Where one analysed frame's time goes, part by part, beside the floor of each part.

    python benchmarks/profile_analysis.py [--traj RUN.nc] [--windows 8] [--repeat 5]
    python benchmarks/profile_analysis.py --task-windows 50 [--long-traj RUN.nc] [--rounds 5]

Times (CPU time of this thread, medians of ``--repeat``) every part of `accumulate`'s work
for one window of a real N = 2500 trajectory (default: a short mean-field run made with
``python -m polyshear simulate`` if the file is missing), then the whole `accumulate`
(one dask thread) per window, read lazily from the file and again from frames already in
memory; what the parts leave over is Python and dask overhead.

The floors come from the work each part must do, at rates measured in the same run:

- memory bandwidth: a NumPy copy of 256 MiB (bytes read + written per second);
- flop rate: a Numba loop of independent multiply-adds over an L1-resident array;
- scatter rate: a Numba loop adding (1, a, b) at random offsets of an array the size of
  `analyze`'s polar accumulator (what the pair binning's adds are made of).

A part's floor is the larger of its bytes over the bandwidth and its flops over the flop
rate (for the binning: or its adds at the scatter rate; for reading: or inflating the
frame's zlib-1 bytes): a lower bound, not a target.
Prints a Markdown table.

``--task-windows W`` instead compares, at the task size of a paper-scale ``analyze`` (W = 50
windows per dask task), the work of one task with its parts, interleaved round by round
(CPU ms per window, medians): the task function on W windows held in memory, the pair
binning and D²_min of the same windows, and `accumulate` over 4W windows read lazily from
the file in tasks of W (one dask thread). The trajectory (default: a mean-field run to strain
1.5, 261 frames, made if missing) must hold 4W + 1 frames.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numba
import numpy as np

from polyshear import box
from polyshear.analysis import d2min as d2min_mod
from polyshear.analysis import fields, kernels, nonaffine, pipeline
from polyshear.trajectory import open_trajectory

T = time.thread_time


def timed(fn, repeat):
    fn()
    out = []
    for _ in range(repeat):
        t = T()
        fn()
        out.append(T() - t)
    return float(np.median(out))


@numba.njit(nogil=True, cache=True)
def _fma_loop(a, n_rep):
    for _ in range(n_rep):
        for i in range(a.shape[0]):
            a[i] = a[i] * 0.999999 + 1e-7
    return a


@numba.njit(nogil=True, cache=True)
def _scatter(acc, idx, v):
    for h in range(idx.shape[0]):
        u = np.uint64(idx[h])
        acc[u] += 1.0
        acc[u + np.uint64(1)] += v[h]
        acc[u + np.uint64(2)] += v[h]


def machine_rates(repeat):
    big = np.ones(2**25)  # 256 MiB
    dst = np.empty_like(big)
    t = timed(lambda: np.copyto(dst, big), repeat)
    bandwidth = 2 * big.nbytes / t
    a = np.ones(2048)
    n_rep = 20000
    t = timed(lambda: _fma_loop(a, n_rep), repeat)
    flops = 2 * a.size * n_rep / t
    n_acc = 12 * 40 * 36  # analyze's polar accumulator: 12 classes x 40 x 36 bins x 3
    rng = np.random.default_rng(0)
    idx = rng.integers(0, n_acc, 2_000_000) * 3
    acc = np.zeros(3 * n_acc)
    v = rng.random(idx.size)
    t = timed(lambda: _scatter(acc, idx, v), repeat)
    return bandwidth, flops, t / idx.size


def ensure_trajectory(path: Path, strain: float = 0.7) -> Path:
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "polyshear", "simulate", "--dissipation", "mean-field", "--strain", str(strain),
                        "--out", str(path), "--seed", "3", "--no-progress"], check=True)
    return path


def task_table(path: Path, w: int, rounds: int) -> None:
    """``--task-windows``: one paper-sized task against its parts (module docstring)."""
    ds = open_trajectory(path, chunks={"frame": w})
    if ds.sizes["frame"] < 4 * w + 1:
        raise SystemExit(f"{path} holds {ds.sizes['frame']} frames; --task-windows {w} needs {4 * w + 1}")
    L = float(ds.attrs["box_length"])
    radius = ds["radius"].values
    opts = pipeline.AnalysisOptions(chunk_windows=w, n_blocks=1)
    edges = pipeline.default_radius_edges(radius, 10)
    classes = fields.reference_classes(radius, pipeline.default_ranges(radius, "exponential"), edges)
    bin_of = np.searchsorted(edges, radius, side="right") - 1
    bin_of[(bin_of < 0) | (bin_of >= edges.size - 1)] = -1
    sl = slice(w, 2 * w + 1)  # a task away from the start
    pos, img, off = ds["position"][sl].values, ds["image"][sl].values, ds["le_offset"][sl].values
    strain = ds["strain"].values[sl]
    starts, ends = np.arange(w), np.arange(1, w + 1)
    u = box.unwrap(pos, img, L, off)
    na = nonaffine.nonaffine_from_unwrapped(u[starts], u[ends], strain[ends] - strain[starts])
    p0, s0 = np.ascontiguousarray(pos[:-1]), np.ascontiguousarray(off[:-1])
    four = ds.isel(frame=slice(0, 4 * w + 1))

    def task():
        pipeline._chunk_sums(pos, img, off, strain, starts, ends, radius, bin_of, edges.size - 1, L, classes,
                             opts.grid, opts.affine_y, opts.relative, opts.d2min_factor)

    def binning():
        fields.bin_pairs(p0, na, L, s0, classes, opts.grid)

    def d2():
        for k in range(w):
            d2min_mod.d2min_frame(p0[k], na[k], radius, L, float(s0[k]))

    def whole():
        pipeline.accumulate(four, opts, num_workers=1)

    jobs = [("one task's function, frames in memory", task, w, T), ("  pair binning of its windows", binning, w, T),
            ("  D2min of its windows", d2, w, T),
            (f"accumulate from the file, 4 tasks of {w} (process CPU)", whole, 4 * w, time.process_time)]
    for _, fn, _, _ in jobs:
        fn()  # compiled and warm
    times = {name: [] for name, *_ in jobs}
    for r in range(rounds):
        for name, fn, per, clock in jobs[r % len(jobs):] + jobs[:r % len(jobs)]:
            t = clock()
            fn()
            times[name].append((clock() - t) / per * 1e3)
    print(f"Paper-sized tasks: {w} windows per task, N = {radius.size}, {path.name}; CPU ms per window, medians of "
          f"{rounds} interleaved rounds; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores.\n")
    print("| job | ms per window | range | / task function |")
    print("|---|---|---|---|")
    ref = float(np.median(times[jobs[0][0]]))
    for name, v in times.items():
        m = float(np.median(v))
        print(f"| {name} | {m:.1f} | {min(v):.1f}-{max(v):.1f} | {m / ref:.2f} |")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traj", type=Path, default=Path("/tmp/polyshear-ab/mf2500.nc"))
    p.add_argument("--windows", type=int, default=8)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--task-windows", type=int, default=0, help="compare one task of this many windows with its parts")
    p.add_argument("--long-traj", type=Path, default=Path("/tmp/polyshear-ab/mf2500-long.nc"))
    p.add_argument("--rounds", type=int, default=5)
    args = p.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if args.task_windows:
        return task_table(ensure_trajectory(args.long_traj, strain=1.5), args.task_windows, args.rounds)
    ds = open_trajectory(ensure_trajectory(args.traj), chunks={"frame": 50})
    W = args.windows
    L = float(ds.attrs["box_length"])
    radius = ds["radius"].values
    n = radius.size
    bandwidth, flop_rate, add_time = machine_rates(args.repeat)

    sl = slice(0, W + 1)
    pos_a, img_a, off_a = ds["position"][sl], ds["image"][sl], ds["le_offset"][sl]
    rows = []
    t_read = timed(lambda: (pos_a.values, img_a.values, off_a.values), args.repeat) / (W + 1)
    pos, img, off = pos_a.values, img_a.values, off_a.values
    strain = ds["strain"].values[sl]

    def unwrap_na():
        u = box.unwrap(pos, img, L, off)
        return nonaffine.nonaffine_from_unwrapped(u[:-1], u[1:], np.diff(strain))

    t_unwrap = timed(unwrap_na, args.repeat) / W
    na = unwrap_na()
    p0, s0 = np.ascontiguousarray(pos[:-1]), np.ascontiguousarray(off[:-1])
    grid = fields.FieldGrid()
    nc = fields.cell_count(L, grid)
    t_cells = timed(lambda: kernels.build_cells(p0[0], L, nc), args.repeat)
    edges = pipeline.default_radius_edges(radius, 10)
    ranges = pipeline.default_ranges(radius, "exponential")
    paper = fields.reference_classes(radius, ranges, edges)
    bins_only = fields.reference_classes(radius, (), edges)
    everyone = fields.reference_classes(radius, [(0.0, radius.max())])
    cart = fields.FieldGrid(r_max=40, xy_extent=40, n_xy=80, polar=False)
    t_bin = timed(lambda: fields.bin_pairs(p0, na, L, s0, paper, grid), args.repeat) / W
    t_polar = timed(lambda: fields.bin_pairs(p0, na, L, s0, bins_only, grid), args.repeat) / W
    t_cart = timed(lambda: fields.bin_pairs(p0, na, L, s0, everyone, cart), args.repeat) / W
    one = fields.bin_pairs(p0[:1], na[:1], L, s0[:1], paper, grid)
    directed = float(one["polar"][..., 0].sum())  # (reference, neighbour) adds of one window
    xy_adds = float(one["xy"][..., 0].sum())
    pairs = 0.5 * float(fields.bin_pairs(p0[:1], na[:1], L, s0[:1], bins_only, grid)["polar"][..., 0].sum())

    def d2():
        for w in range(W):
            d2min_mod.d2min_frame(p0[w], na[w], radius, L, float(s0[w]))

    t_d2 = timed(d2, args.repeat) / W
    _, n_neigh = d2min_mod.d2min_frame(p0[0], na[0], radius, L, float(s0[0]))
    bin_of = np.searchsorted(edges, radius, side="right") - 1
    bin_of = np.clip(bin_of, 0, edges.size - 2)

    def msd():
        sq = (na**2).sum(axis=-1)
        return np.stack([np.bincount(bin_of, weights=row, minlength=edges.size - 1) for row in sq])

    t_msd = timed(msd, args.repeat) / W
    opts = pipeline.AnalysisOptions()
    short = ds.isel(frame=slice(0, 4 * W + 1))
    pipeline.accumulate(short.isel(frame=slice(0, 3)), opts, num_workers=1)
    t = time.process_time()
    acc = pipeline.accumulate(short, opts, num_workers=1)
    t_all = (time.process_time() - t) / acc["n_windows"]
    # the same from frames already in memory: what the whole spends beyond reading
    in_memory = short.load()
    pipeline.accumulate(in_memory.isel(frame=slice(0, 3)), opts, num_workers=1)  # its kernels' signatures
    t = time.process_time()
    pipeline.accumulate(in_memory, opts, num_workers=1)
    t_memory = (time.process_time() - t) / acc["n_windows"]
    tasks = len(pipeline.plan_chunks(acc["n_windows"], opts.n_blocks,
                                     pipeline.windows_per_task(opts.chunk_windows, n)))

    # floors: bytes / bandwidth, flops / flop rate, adds at the scatter rate
    frame_bytes = n * 2 * (8 + 8)
    # zlib level 1 on the frame's byte-shuffled data, as stored: its inflate is the floor
    raw = b"".join(np.ascontiguousarray(a[0]).view(np.uint8).reshape(-1, a.itemsize).T.tobytes() for a in (pos, img))
    packed = zlib.compress(raw, 1)
    fl_read = max(frame_bytes / bandwidth, timed(lambda: zlib.decompress(packed), args.repeat))
    fl_unwrap = 6 * 16 * n / bandwidth  # read pos, image, u twice; write u, Δr_NA
    fl_cells = 10 * 8 * n / bandwidth  # cell index, counting sort, cell-ordered copies
    flops_pair = 45  # separation, r, 1/r, angle polynomial, bins, v·r̂ both ways, sin 2θ
    fl_bin = max(pairs * flops_pair / flop_rate, (directed + xy_adds) * add_time)
    fl_polar = max(pairs * flops_pair / flop_rate, directed * add_time)
    cart_pairs = pairs  # every disk a reference: the same unordered pairs
    fl_cart = max(cart_pairs * 12 / flop_rate, 2 * cart_pairs * add_time)
    neigh = float(n_neigh.sum())
    # every disk must test the disks within its reach factor (R_i + R_max) (8 flops each)
    reach = d2min_mod.DEFAULT_FACTOR * (radius + radius.max())
    tests = float(np.sum(np.pi * reach**2) * n / L**2)
    fl_d2 = (tests * 8 + neigh * 30) / flop_rate
    fl_msd = 3 * 16 * n / bandwidth

    def row(name, t, floor, work):
        rows.append([name, f"{t * 1e6:.0f}", f"{floor * 1e6:.0f}", f"{t / floor:.1f}x" if floor else "-", work])

    row("read and decompress one frame (position, image)", t_read, fl_read,
        f"{frame_bytes / 1e3:.0f} kB raw, {len(packed) / 1e3:.0f} kB as zlib-1 (floor: its inflate)")
    row("unwrap + nonaffine displacement", t_unwrap, fl_unwrap, f"{6 * 16 * n / 1e3:.0f} kB moved")
    row("cell list (one build; the binning and D2min build their own)", t_cells, fl_cells, f"{10 * 8 * n / 1e3:.0f} kB moved")
    row("pair binning, analyze's classes (polar + Cartesian, fused)", t_bin, fl_bin,
        f"{pairs / 1e6:.2f} M pairs < r_max, {directed / 1e6:.2f} M polar + {xy_adds / 1e6:.2f} M Cartesian adds")
    row("  of which: polar grid alone (radius bins, no named ranges)", t_polar, fl_polar, f"{directed / 1e6:.2f} M adds")
    row("Cartesian field alone, every disk a reference (freud's job)", t_cart, fl_cart,
        f"{2 * cart_pairs / 1e6:.2f} M adds")
    row("D2min (neighbours within 1.2 (R_i + R_j))", t_d2, fl_d2,
        f"{tests / 1e3:.0f} k distance tests, {neigh / 1e3:.0f} k neighbours")
    row("per-size msd (squares, bincount)", t_msd, fl_msd, f"{n} disks")
    parts = t_read + t_unwrap + t_bin + t_d2 + t_msd
    row("whole accumulate per window (1 dask thread)", t_all, fl_read + fl_unwrap + fl_bin + fl_d2 + fl_msd,
        f"parts above sum to {parts * 1e6:.0f}; {acc['n_windows']} windows in {tasks} tasks")
    row("  the same from frames in memory (no reading)", t_memory, fl_unwrap + fl_bin + fl_d2 + fl_msd,
        f"parts above less reading: {(parts - t_read) * 1e6:.0f}")
    print(f"One analysed window, N = {n}, L = {L:.1f}, {args.traj.name}; CPU time of one thread, medians of "
          f"{args.repeat}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores.")
    print(f"Machine, this run: copy bandwidth {bandwidth / 1e9:.1f} GB/s, multiply-add loop {flop_rate / 1e9:.1f} "
          f"Gflop/s, random (1, a, b) add into a {12 * 40 * 36 * 3 * 8 // 1024} KiB array {add_time * 1e9:.2f} ns.\n")
    print("| part | µs per window | floor µs | over floor | work |")
    print("|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
