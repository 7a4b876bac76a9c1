"""The polar layers' order, side by side: named ranges first (0.5.5) against radius bins first.

`polyshear.analysis.fields.polar_layers` puts each class into the first layer that holds
none of its disks. Until 0.5.5 it took the classes in index order, named ranges first: the
two named ranges of `analyze` went into the first layer and the radius bins they overlap
spilled into a second, so both layers held a share of the radius bins. Since 0.5.6 the
radius bins go first: they share the first layer, which gives every disk a class, and the
named ranges take a sparse second one. The sums are the same bits either way (each
accumulator entry still gets its terms in pair order); this script checks that and times
both orders in one process, rounds interleaved, CPU time, medians of the per-round ratios:

- one frame of `bench_analysis.py` (N = 2500, α = 10), `analyze`'s classes (10 radius
  bins + the paper's two ranges, the default grids) and the paper preset's grid (80
  radial bins, 12 size bins, a ±10 Cartesian field);
- the whole `accumulate` over a trajectory (default: the N = 2500 mean-field run of
  `analysis_before_after.py`), at the default options and at the paper preset's.

    python benchmarks/layer_order.py [--traj RUN.nc] [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_analysis  # noqa: E402

from polyshear.analysis import fields, pipeline  # noqa: E402
from polyshear.paper import presets, steps  # noqa: E402
from polyshear.trajectory import open_trajectory  # noqa: E402

BINS_FIRST = fields.polar_layers


def named_first(classes, stride):
    """`fields.polar_layers` as 0.5.5 had it: the classes in index order, named ranges first."""
    return BINS_FIRST(classes, stride, order=range(classes.n_classes))


ORDERS = {"named ranges first": named_first, "radius bins first": BINS_FIRST}


def side_by_side(run, rounds):
    """{order: seconds per call} over interleaved rounds, the per-round ratios and whether the outputs agree."""
    outs = {}
    for name, layers in ORDERS.items():
        fields.polar_layers = layers
        outs[name] = run()  # also the warm-up
    first, second = outs.values()
    same = all(np.array_equal(first[k], second[k]) for k in first)
    times = {name: [] for name in ORDERS}
    for k in range(rounds):
        for name in (list(ORDERS) if k % 2 == 0 else reversed(list(ORDERS))):
            fields.polar_layers = ORDERS[name]
            start = time.process_time()
            run()
            times[name].append(time.process_time() - start)
    fields.polar_layers = BINS_FIRST
    ratio = np.array(times["named ranges first"]) / np.array(times["radius bins first"])
    return times, ratio, same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--traj", type=Path, default=Path("/tmp/polyshear-ab/mf2500.nc"))
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    pos, disp, radius, L = bench_analysis.paper_frame()
    shift = 0.37 * L
    ranges = pipeline.default_ranges(radius, "exponential")
    step = steps.analysis(presets.resolve("paper"), "accumulate", "alpha10")
    preset = steps.analysis_options(step.params, "exponential", 10.0)
    frame_jobs = {
        "one frame, analyze's classes": (fields.reference_classes(radius, ranges, pipeline.default_radius_edges(radius, 10)),
                                         fields.FieldGrid()),
        "one frame, the preset's grid": (fields.reference_classes(radius, ranges, np.asarray(preset.radius_bins)),
                                         preset.grid),
    }
    rows = []
    for name, (classes, grid) in frame_jobs.items():
        layers = {order: f(fields.distinct_classes(classes)[0], 1) for order, f in ORDERS.items()}
        held = {order: (lay >= 0).sum(axis=1).tolist() for order, lay in layers.items()}
        times, ratio, same = side_by_side(lambda: fields.bin_pairs(pos, disp, L, [shift], classes, grid), args.rounds)
        rows.append((name, 1, times, ratio, same, held))
    if args.traj.exists():
        ds = open_trajectory(args.traj, chunks={"frame": 50})
        for name, options in (("accumulate, default options", pipeline.AnalysisOptions()),
                              ("accumulate, the preset's options", preset)):
            n_windows = []

            def run(options=options):
                acc = pipeline.accumulate(ds, options, num_workers=1)
                n_windows.append(acc["n_windows"])
                return acc["sums"]
            times, ratio, same = side_by_side(run, args.rounds)
            rows.append((name, n_windows[0], times, ratio, same, None))
    else:
        print(f"{args.traj} not found: only the one-frame jobs (make it with analysis_before_after.py)")
    print(f"{args.rounds} interleaved rounds in one process, CPU ms per frame or window, medians\n")
    print("| job | named ranges first ms | radius bins first ms | ratio (range) | same bits | disks per layer, before → after |")
    print("|---|---|---|---|---|---|")
    for name, per, times, ratio, same, held in rows:
        before, after = (statistics.median(times[o]) / per * 1e3 for o in ORDERS)
        layout = f"{held['named ranges first']} → {held['radius bins first']}" if held else ""
        print(f"| {name} | {before:.1f} | {after:.1f} | {np.median(ratio):.3f}x ({ratio.min():.2f}-{ratio.max():.2f}) "
              f"| {'yes' if same else 'NO'} | {layout} |")


if __name__ == "__main__":
    main()
