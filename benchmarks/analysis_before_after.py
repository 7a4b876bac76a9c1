"""Analysis cost before and after a change, side by side: two source trees, alternating rounds.

    python benchmarks/analysis_before_after.py --old /tmp/old_analysis [--traj RUN.nc] [--rounds 5]

``--old`` is a checkout of the earlier revision (``git archive REV | tar -x -C DIR``).
Every round starts one fresh process per tree (the order alternates from round to round,
so a changing machine load hits both alike) and times, in CPU seconds of that process:

- the pair binning of ``analyze`` (10 radius bins + the paper's two ranges, the default
  grids) over the first windows of the trajectory;
- the like-for-like Cartesian job of `bench_analysis.py` (every disk a reference, one
  80 × 80 grid over ±40, no polar grid) on the same windows, and freud's AABBQuery with
  three weighted histogram2d doing that job (once per round, in the new tree's process);
- D²_min (`d2min.d2min_frame`, the default neighbour factor) on the same windows;
- the whole `accumulate` (every analysis, one dask thread) over the trajectory, per window;
- the same at the paper preset's analysis settings (``preset accumulate``: the options of
  its α = 10 ``accumulate`` step, `polyshear.paper.steps.analysis_options`; 80 radial bins,
  12 size bins, a ±10 Cartesian field), the bins from the distribution whatever the run.

Prints the medians of the per-round ratios old / new as a Markdown table. The trajectory
defaults to a short N = 2500 mean-field run made with ``python -m polyshear simulate``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]

CHILD = r'''
import json, sys, time
import numpy as np
import polyshear
assert polyshear.__file__.startswith(sys.argv[1]), polyshear.__file__
from polyshear import box
from polyshear.analysis import fields, nonaffine, pipeline
from polyshear.trajectory import open_trajectory

path, n_win, with_freud = sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"
ds = open_trajectory(path, chunks={"frame": 50})
L = float(ds.attrs["box_length"])
radius = ds["radius"].values
pos = ds["position"][: n_win + 1].values
u = box.unwrap(pos, ds["image"][: n_win + 1].values, L, ds["le_offset"][: n_win + 1].values)
strain = ds["strain"].values[: n_win + 1]
na = nonaffine.nonaffine_from_unwrapped(u[:-1], u[1:], np.diff(strain))
pos, off = pos[:-1], ds["le_offset"].values[:n_win]
edges = pipeline.default_radius_edges(radius, 10)
paper = fields.reference_classes(radius, pipeline.default_ranges(radius, "exponential"), edges)
everyone = fields.reference_classes(radius, [(0.0, radius.max())])
cart = fields.FieldGrid(r_max=40, xy_extent=40, n_xy=80, polar=False)
from polyshear.analysis import d2min
jobs = {"binning": lambda: fields.bin_pairs(pos, na, L, off, paper, fields.FieldGrid()),
        "cartesian": lambda: fields.bin_pairs(pos, na, L, off, everyone, cart),
        "d2min": lambda: [d2min.d2min_frame(pos[w], na[w], radius, L, float(off[w])) for w in range(n_win)]}
out = {}
for name, fn in jobs.items():
    fn()  # compilation or cache load
    t = time.process_time()
    fn()
    out[name] = (time.process_time() - t) / n_win
def per_window(opts):
    """CPU seconds per window of `accumulate` over the trajectory (after a warm-up on 3 frames)."""
    pipeline.accumulate(ds.isel(frame=slice(0, 3)), opts, num_workers=1)
    t = time.process_time()
    acc = pipeline.accumulate(ds, opts, num_workers=1)
    return (time.process_time() - t) / acc["n_windows"]
from polyshear.paper import presets, steps
step = steps.analysis(presets.resolve("paper"), "accumulate", "alpha10")
out["accumulate"] = per_window(pipeline.AnalysisOptions())
out["preset accumulate"] = per_window(steps.analysis_options(step.params, "exponential", 10.0))
if with_freud:
    sys.path.insert(0, sys.argv[5])
    from bench_analysis import freud_baseline
    run = freud_baseline(pos[0], na[0], L, off[0])
    run()
    t = time.process_time()
    run()
    out["freud"] = time.process_time() - t
print(json.dumps(out))
'''


def child(tree: Path, traj: Path, n_win: int, freud: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    args = [sys.executable, "-c", CHILD, str(tree), str(traj), str(n_win), "1" if freud else "0", str(HERE / "benchmarks")]
    run = subprocess.run(args, env=env, cwd=tree, capture_output=True, text=True)
    if run.returncode:
        raise SystemExit(run.stderr)
    return json.loads(run.stdout.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--old", type=Path, required=True, help="source tree of the earlier revision")
    p.add_argument("--new", type=Path, default=HERE, help="source tree of the later revision (default: this one)")
    p.add_argument("--traj", type=Path, default=Path("/tmp/polyshear-ab/mf2500.nc"))
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--windows", type=int, default=8, help="windows timed by the binning jobs")
    p.add_argument("--no-freud", action="store_true")
    args = p.parse_args()
    if not args.traj.exists():
        args.traj.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "polyshear", "simulate", "--dissipation", "mean-field", "--strain", "0.7",
                        "--out", str(args.traj), "--seed", "3", "--no-progress"], check=True, cwd=args.new,
                       env=dict(os.environ, PYTHONPATH=str(args.new)))
    rounds = []
    for k in range(args.rounds):
        order = [("old", args.old), ("new", args.new)][:: 1 if k % 2 == 0 else -1]
        r = {tag: child(tree, args.traj, args.windows, tag == "new" and not args.no_freud) for tag, tree in order}
        rounds.append(r)
        print(f"round {k + 1}: " + ", ".join(f"{t} {json.dumps({a: round(b * 1e3, 2) for a, b in v.items()})}"
                                             for t, v in r.items()), file=sys.stderr)
    print(f"Before / after, {args.rounds} alternating rounds, CPU ms per window (medians), load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores, trajectory {args.traj.name}\n")
    print("| job | before ms | after ms | before / after (median of rounds) | range |")
    print("|---|---|---|---|---|")
    for job in ("binning", "cartesian", "d2min", "accumulate", "preset accumulate"):
        old = [r["old"][job] for r in rounds]
        new = [r["new"][job] for r in rounds]
        ratio = [o / n for o, n in zip(old, new)]
        print(f"| {job} | {np.median(old) * 1e3:.1f} | {np.median(new) * 1e3:.1f} | {np.median(ratio):.2f}x | "
              f"{min(ratio):.2f}-{max(ratio):.2f} |")
    if not args.no_freud:
        for tag in ("old", "new"):
            ratio = [r["new"]["freud"] / r[tag]["cartesian"] for r in rounds]
            print(f"| freud / {tag} Cartesian job (same round) | | | {np.median(ratio):.0f}x | "
                  f"{min(ratio):.0f}-{max(ratio):.0f} |")


if __name__ == "__main__":
    main()
