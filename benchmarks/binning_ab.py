"""The pair-binning kernel of a git revision against the working tree's, side by side in one process.

Both `polyshear/analysis/binning.py` sources (``git show REV:...`` and the file on disk)
are written to a temporary folder and compiled there without Numba's cache, so neither
side has a cached or a freshly compiled kernel the other lacks. They share the rest of
the package (its `pair_geometry` and `kernels` included), so this compares changes to the
binning module alone. `fields.bin_pairs` looks the kernel up at call time, and each job
runs once per kernel per round, rounds interleaved and alternating which goes first, CPU
time, medians of the per-round ratios. Before timing, each job checks that both kernels
give the same sums, bit for bit.

Jobs: one frame of `bench_analysis.py` (N = 2500, α = 10) binned three ways (freud's
Cartesian job, `analyze`'s classes and the paper preset's grid), and `accumulate` over
the first ``--frames`` frames of a trajectory (``--traj``; for instance a paper-scale run
from a `--preset paper` cache) at the default options and at the preset's.

    python benchmarks/binning_ab.py --baseline REV [--traj RUN.nc] [--frames 101] [--rounds 9]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_analysis  # noqa: E402

from polyshear.analysis import binning, fields, pipeline  # noqa: E402
from polyshear.paper import presets, steps  # noqa: E402
from polyshear.trajectory import open_trajectory  # noqa: E402

SOURCE = Path(binning.__file__)


def compiled_module(source: str, path: Path):
    """The module of ``source``, written to ``path`` and imported, its kernels compiled without the cache."""
    path.write_text(source.replace("cache=True", "cache=False"))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compiled(source: str, path: Path):
    """The kernel of ``source``, written to ``path`` and compiled without the cache."""
    return compiled_module(source, path).bin_pairs_frames


def side_by_side(job, kernels, rounds, clock=time.process_time):
    """Per-call CPU seconds of each kernel over interleaved rounds, and whether each one's sums
    are bit for bit those of the first kernel (``job()`` returns the sums)."""
    package = binning.bin_pairs_frames

    def run(kernel):
        binning.bin_pairs_frames = kernel  # fields.bin_pairs looks it up at call time
        try:
            return job()
        finally:
            binning.bin_pairs_frames = package
    sums = {name: run(kernel) for name, kernel in kernels.items()}  # also compiles
    first = next(iter(sums.values()))
    same = {name: all(np.array_equal(s[key], first[key]) for key in s) for name, s in sums.items()}
    times = {name: [] for name in kernels}
    for k in range(rounds):
        for name in (list(kernels) if k % 2 == 0 else reversed(list(kernels))):
            start = clock()
            run(kernels[name])
            times[name].append(clock() - start)
    return times, same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="git revision whose binning.py is the baseline")
    parser.add_argument("--traj", type=Path, help="a trajectory for the accumulate jobs")
    parser.add_argument("--frames", type=int, default=101)
    parser.add_argument("--rounds", type=int, default=9)
    args = parser.parse_args()
    old = subprocess.run(["git", "show", f"{args.baseline}:polyshear/analysis/binning.py"], cwd=SOURCE.parent,
                         capture_output=True, text=True, check=True).stdout
    pos, disp, radius, L = bench_analysis.paper_frame()
    shift = 0.37 * L
    ranges = pipeline.default_ranges(radius, "exponential")
    preset = steps.analysis_options(steps.analysis(presets.resolve("paper"), "accumulate", "alpha10").params,
                                    "exponential", 10.0)
    frame_jobs = {
        "one frame, Cartesian (freud's job)": (
            fields.reference_classes(radius, [(0.0, radius.max())]),
            fields.FieldGrid(r_max=bench_analysis.R_MAX, xy_extent=bench_analysis.R_MAX, n_xy=80, polar=False)),
        "one frame, analyze's classes": (
            fields.reference_classes(radius, ranges, pipeline.default_radius_edges(radius, 10)), fields.FieldGrid()),
        "one frame, the preset's grid": (
            fields.reference_classes(radius, ranges, np.asarray(preset.radius_bins)), preset.grid),
    }
    jobs = {name: (1, lambda c=classes, g=grid: fields.bin_pairs(pos, disp, L, [shift], c, g))
            for name, (classes, grid) in frame_jobs.items()}
    if args.traj is not None:
        ds = open_trajectory(args.traj).isel(frame=slice(0, args.frames))
        for name, options in (("accumulate, default options", pipeline.AnalysisOptions()),
                              ("accumulate, the preset's options", preset)):
            n_windows = pipeline.accumulate(ds, options, num_workers=1)["n_windows"]
            jobs[name] = (n_windows, lambda o=options: pipeline.accumulate(ds, o, num_workers=1)["sums"])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        kernels = {"baseline": compiled(old, Path(tmp) / "binning_baseline.py"),
                   "working tree": compiled(SOURCE.read_text(), Path(tmp) / "binning_tree.py")}
        for name, (per, job) in jobs.items():
            print(f"{name} ...", file=sys.stderr, flush=True)
            times, same = side_by_side(job, kernels, args.rounds)
            rows.append((name, per, times, same["working tree"]))
    print(f"`binning.py` of {args.baseline} against the working tree's: {args.rounds} interleaved rounds in one "
          "process, CPU ms per frame or window, medians\n")
    print("| job | baseline ms | working tree ms | baseline / tree (range) | same sums |")
    print("|---|---|---|---|---|")
    for name, per, times, same in rows:
        ratio = np.array(times["baseline"]) / np.array(times["working tree"])
        base, tree = (statistics.median(times[k]) / per * 1e3 for k in ("baseline", "working tree"))
        print(f"| {name} | {base:.1f} | {tree:.1f} | {np.median(ratio):.3f}x ({ratio.min():.2f}-{ratio.max():.2f}) "
              f"| {'yes' if same else 'NO'} |")


if __name__ == "__main__":
    main()
