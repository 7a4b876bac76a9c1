"""Where the pair binning's time goes: its loops cut off one after another, and its adds moved.

Variants of `polyshear.analysis.binning` are made from its source (written to a temporary
folder, compiled without Numba's cache, the package's own source too) and timed on
`bench_analysis.py`'s frame (N = 2500, α = 10, r_max 40) against the package's kernel,
rounds interleaved, CPU time, medians:

- **gather only**: each buffer of candidates returns before the geometry;
- **+ geometry**: returns before the list of kept candidates;
- **+ kept list**: returns before the adds;
- **adds into L1**: every add lands in the first 32 KB of its accumulator (the same
  instructions, accumulators that stay in L1: how much the adds' cache misses cost);
- **one store per add**: each add is a single store (no read-modify-write chain);
- **without the near-edge pass**, **first layer only** (the polar adds of the radius bins,
  none of the named ranges' layer) and **without the Cartesian adds**: one part of the
  adds left out, so the share it leaves is what that part costs;
- **near-edge pass every buffer**: 0.5.6's way, the same sums: the pass over the kept pairs
  runs for every buffer, not only for those with a flagged pair;
- **the package, from the cache**: the package's kernel as `analyze` runs it, loaded from
  Numba's cache rather than compiled here (the same source).

The other variants give wrong sums, on purpose; the first three bin nothing. Two jobs:
``cartesian`` (every disk a reference, one 80 × 80 grid over ±40, no polar grid: freud's
job) and ``classes`` (`analyze`'s 10 radius bins + 2 ranges, the default grids).

``--geometry``: the geometry loop alone (`polyshear.analysis.pair_geometry.geometry`) on
one full buffer of a disk's separations (its 13 arrays, 213 KB, stay in L2), in ns per
candidate, and with one part of its work left out at a time (wrong results, on purpose):
what each part costs when the loop runs from cache, as in the kernel.

    python benchmarks/binning_phases.py [--rounds 7] [--geometry]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_analysis  # noqa: E402
from binning_ab import compiled, compiled_module, side_by_side  # noqa: E402

import numba  # noqa: E402
from host import cpu_name  # noqa: E402

from polyshear.analysis import binning, fields, pair_geometry  # noqa: E402

ADD = '''    u = np.uint64(base)
    acc[u] += 1.0
    acc[u + np.uint64(1)] += a
    acc[u + np.uint64(2)] += b'''
CUTS = {  # variant: (text to find, text to put in its place)
    "gather only": ("    g_ir, g_pf, g_pb, g_cf, g_cb, keep, g_near = g[0]",
                    "    if cnt >= 0:\n        return\n    g_ir, g_pf, g_pb, g_cf, g_cb, keep, g_near = g[0]"),
    "+ geometry": ("    n_keep = 0\n", "    if cnt >= 0:\n        return\n    n_keep = 0\n"),
    "+ kept list": ("    # the polar and the Cartesian adds", "    if cnt >= 0:\n        return\n    # the polar and the Cartesian adds"),
    "adds into L1": (ADD, ADD.replace("u = np.uint64(base)", "u = np.uint64(base) & np.uint64(4095)")),
    "one store per add": (ADD, "    acc[np.uint64(base) + np.uint64(1)] = a"),
    "without the near-edge pass": ("    for h in range(n_keep if flagged or not even else 0):",
                                   "    for h in range(0):"),
    # 0.5.6: the pass tested every kept pair of every buffer, flagged ones or not (the same sums)
    "near-edge pass every buffer": ("flagged > 0, g_k,", "True, g_k,"),
    "first layer only": ("    for layer in range(s_layers.shape[0]):", "    for layer in range(min(1, s_layers.shape[0])):"),
    "without the Cartesian adds": ("    _xy_adds(n_keep, keep,", "    if n_keep < 0:\n        _xy_adds(n_keep, keep,"),
}


def cut_source(module, cuts, name: str) -> str:
    """``module``'s source with each (old, new) of ``cuts`` replaced; each old must match once."""
    source = Path(module.__file__).read_text()
    for old, new in cuts:
        if source.count(old) != 1:
            raise SystemExit(f"{Path(module.__file__).name} changed: the cut for {name!r} no longer matches once")
        source = source.replace(old, new)
    return source


def variant(name: str, folder: Path):
    """The kernel of the binning module with one cut or change (one or more replacements), compiled in ``folder``."""
    cut = CUTS.get(name, [])  # "the package": its own source, compiled the same way
    source = cut_source(binning, [cut] if isinstance(cut, tuple) else cut, name)
    return compiled(source, folder / f"binning_{len(list(folder.iterdir()))}.py")


GEOMETRY_CUTS = {  # part left out: (text to find, text to put in its place), each once in pair_geometry.py
    "the square root and 1/r": [("        r = math.sqrt(r2)\n        inv_r = 1.0 / r\n", "        r = r2\n        inv_r = r2\n")],
    "the float32 quotient": [("np.float64(np.float32(min(ax, ay)) / np.float32(max(max(ax, ay), 1e-30)))",
                              "min(ax, ay) * max(ax, ay)")],
    "the arctangent's polynomial": [("        ang = t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * "
                                     "(-0.0851330 + t2 * 0.0208351))))\n", "        ang = t2\n")],
    "v·r̂ both ways and sin 2θ": [("        g_vf[g] = vx * ux + vy * uy\n", ""), ("        g_vb[g] = -(vx * ux + vy * uy)\n", ""),
                                  ("        g_s2[g] = 2.0 * ux * uy\n", "")],
    "the two polar offsets": [("        g_pf[g] = np.int64(np.int32((ir * n_theta + it) * 3.0))\n"
                               "        g_pb[g] = np.int64(np.int32((ir * n_theta + it_back) * 3.0))\n", "")],
}


def geometry_variant(name: str, cuts, path: Path):
    """A jitted loop calling the geometry of pair_geometry.py with ``cuts`` applied, compiled from ``path``."""
    geometry = compiled_module(cut_source(pair_geometry, cuts, name), path).geometry

    @numba.njit
    def repeat(times, cnt, dx, dy, vx, vy, par, ints, floats):
        for _ in range(times):
            geometry(cnt, dx, dy, vx, vy, 0.01, -0.02, False, par[0], par[1], int(par[2]), par[3], int(par[4]),
                     par[5], par[6], int(par[7]), ints[0], ints[1], ints[2], floats[0], floats[1], floats[2],
                     ints[3], ints[4], ints[5])
    return repeat


def geometry_alone(rounds: int) -> None:
    """The ``--geometry`` table: ns per candidate of the geometry loop, whole and with parts left out."""
    pos, disp, radius, L = bench_analysis.paper_frame()
    grid = fields.FieldGrid()
    d = pos[1:] - pos[0]
    d -= L * np.round(d / L)  # disk 0's separations (minimum image), as a buffer holds them
    cnt = min(binning.BUFFER, len(d))
    dx, dy = d[:cnt, 0].copy(), d[:cnt, 1].copy()
    vx, vy = disp[1:cnt + 1, 0].copy(), disp[1:cnt + 1, 1].copy()
    par = np.array([grid.r_max ** 2, grid.n_r / grid.r_max, grid.n_r, grid.n_theta / (2 * np.pi), grid.n_theta,
                    grid.xy_extent, grid.n_xy / (2 * grid.xy_extent), grid.n_xy])
    ints, floats = np.zeros((6, binning.BUFFER), dtype=np.int64), np.zeros((3, binning.BUFFER))
    with tempfile.TemporaryDirectory() as tmp:
        loops = {"the package's geometry": geometry_variant("the package", [], Path(tmp) / "geometry_0.py")}
        for k, (name, cuts) in enumerate(GEOMETRY_CUTS.items(), 1):
            loops[f"without {name}"] = geometry_variant(name, cuts, Path(tmp) / f"geometry_{k}.py")
        times = {name: [] for name in loops}
        repeats = 2000
        for loop in loops.values():
            loop(1, cnt, dx, dy, vx, vy, par, ints, floats)  # compiles
        for k in range(rounds):
            for name in (list(loops) if k % 2 == 0 else reversed(list(loops))):
                start = time.thread_time()
                loops[name](repeats, cnt, dx, dy, vx, vy, par, ints, floats)
                times[name].append((time.thread_time() - start) / repeats / cnt)
    print(f"\ngeometry alone: one buffer of {cnt} candidates, {rounds} interleaved rounds of {repeats} calls, CPU time, "
          f"medians; {cpu_name()}\n")
    print("| loop | ns per candidate | against the package's (range) |")
    print("|---|---|---|")
    base = np.array(times["the package's geometry"])
    for name, t in times.items():
        share = np.array(t) / base
        print(f"| {name} | {statistics.median(t) * 1e9:.2f} | {np.median(share):.2f} ({share.min():.2f}-{share.max():.2f}) |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--geometry", action="store_true", help="the geometry loop alone, in ns per candidate")
    args = parser.parse_args()
    if args.geometry:
        geometry_alone(args.rounds)
        return
    pos, disp, radius, L = bench_analysis.paper_frame()
    shift = 0.37 * L
    edges = np.geomspace(radius.min(), radius.max(), 11)
    jobs = {
        "cartesian": (fields.reference_classes(radius, [(0.0, radius.max())]),
                      fields.FieldGrid(r_max=bench_analysis.R_MAX, xy_extent=bench_analysis.R_MAX, n_xy=80,
                                       polar=False)),
        "classes": (fields.reference_classes(radius, [(0.80, 0.84), (2.0, 2.8)], edges), fields.FieldGrid()),
    }
    with tempfile.TemporaryDirectory() as tmp:
        # the package's own kernel is compiled here too, as the variants are, so that a difference
        # between cached and freshly compiled code cannot bias the shares; the last row measures it
        kernels = {name: variant(name, Path(tmp)) for name in ["the package", *CUTS]}
        kernels["the package, from the cache"] = binning.bin_pairs_frames
        for job, (classes, grid) in jobs.items():
            times, same = side_by_side(lambda c=classes, g=grid: fields.bin_pairs(pos, disp, L, [shift], c, g),
                                       kernels, args.rounds, clock=time.thread_time)
            base = np.array(times["the package"])
            print(f"\n{job}: one frame, N = {len(radius)}, {args.rounds} interleaved rounds, CPU time, medians\n")
            print("| kernel | ms | share of the package's time (range) | same sums |")
            print("|---|---|---|---|")
            for name, t in times.items():
                share = np.array(t) / base
                print(f"| {name} | {statistics.median(t) * 1e3:.1f} | {np.median(share):.2f} "
                      f"({share.min():.2f}-{share.max():.2f}) | {'yes' if same[name] else 'no'} |")


if __name__ == "__main__":
    main()
