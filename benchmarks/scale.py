"""Per-particle cost of a step at N = 2500 ... 160 000, both models, and the peak memory of
simulating N = 160 000.

Large systems are the relaxed N = 2500 packing (α = 10, φ = 0.93, durian) tiled k × k (at
strain 0 the packing is periodic, so the tiling is a relaxed packing of k² N disks in a
box k L wide: the same local structure, no hour-long relaxation). For each size: a
warm-up (compilation, and the shear starting from rest), then rounds that time one chunk
of steps per size and model in turn (CPU time of this thread), medians; the ratio is
ns per particle-step against N = 2500 of the same model.

Memory: ``--rss`` runs, in a fresh process, the ``simulate`` command (``polyshear.cli.main``)
on the tiled N = 160 000 packing for a short run (3 frames, the transient 0) and reports
its peak resident set (``ru_maxrss``) beside that of the same process before the command
(Python, imports and the packing).

``--tolerances`` adds contact rows at other solver tolerances, timed in the same rounds
(the contact / mean-field ratio of each beside the default's, and its CG iterations per step),
for the tolerance trade of docs/performance.md ("Tolerance").

    python benchmarks/scale.py [--sizes 2500 40000 160000] [--rounds 3] [--rss] [--tolerances 2e-3 5e-3]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_simulate import cached_packing  # noqa: E402

from polyshear.dynamics import Integrator, State  # noqa: E402
from polyshear.spec import SimulationSpec  # noqa: E402

BASE = SimulationSpec(n=2500)


def tiled(k: int):
    """(radii, positions, box side) of the N = 2500 packing tiled k × k."""
    radii, positions, box_length = cached_packing(BASE)
    shifts = np.array([(a, b) for b in range(k) for a in range(k)], dtype=np.float64) * box_length
    return (np.tile(radii, k * k), (positions[None, :, :] + shifts[:, None, :]).reshape(-1, 2), k * box_length)


def tiles_for(n: int) -> int:
    k = int(round((n / BASE.n) ** 0.5))
    if k * k * BASE.n != n:
        raise SystemExit(f"N = {n} is not 2500 times a square")
    return k


def per_particle(sizes, rounds: int, tolerances=(), preshear: float = 0.0,
                 preconditioner: str | None = None) -> tuple[dict, dict]:
    """(ns per particle-step, CG iterations per step) by (N, model); a model "contact TOL" is
    the contact model at solver tolerance TOL (under ``preconditioner``, default the spec's).
    ``preshear``: every model starts from the state the default contact model reaches at
    this strain (0: from rest)."""
    runs = {}
    models = ["mean-field", "contact"] + [f"contact {t:g}" for t in tolerances]
    for n in sizes:
        radii, positions, box_length = tiled(tiles_for(n))
        start = State.at_rest(positions)
        if preshear > 0:
            shear = BASE.replace(n=n)
            Integrator(shear, radii, box_length).advance(start, int(round(preshear / shear.strain_per_step)))
        for model in models:
            spec = BASE.replace(n=n, dissipation=model.split()[0])
            if " " in model:
                spec = spec.replace(solver_tolerance=float(model.split()[1]),
                                    preconditioner=preconditioner or spec.preconditioner)
            integ, state = Integrator(spec, radii, box_length), start.copy()
            integ.advance(state, 200)  # compile, leave the starting state
            # whole chunks of rebuilds (one every ~100 steps): at least 150 steps
            steps = max(150, int(2e8 / n / (4 if model != "mean-field" else 1) / 40))
            runs[n, model] = dict(integ=integ, state=state, steps=steps, times=[], iterations=[])
    for _ in range(rounds):
        for (n, model), run in runs.items():
            start = time.thread_time()
            run["integ"].advance(run["state"], run["steps"])
            run["times"].append((time.thread_time() - start) / run["steps"] / n * 1e9)
            run["iterations"].append(run["integ"].solver_iterations / run["steps"])
    return ({key: statistics.median(run["times"]) for key, run in runs.items()},
            {key: statistics.mean(run["iterations"]) for key, run in runs.items()})


def rss_worker(n: int) -> None:
    from polyshear import cli, packing

    built = tiled(tiles_for(n))
    packing.jammed_packing = lambda _spec: built
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR", "/tmp")) as folder, \
            open(os.devnull, "w") as null, contextlib.redirect_stderr(null):
        code = cli.main(["simulate", "--n", str(n), "--transient", "0", "--strain", "0.01", "--out", f"{folder}/t.nc"])
        size = Path(folder, "t.nc").stat().st_size
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"{code} {before} {after} {size}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2500, 40000, 160000])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--rss", action="store_true")
    parser.add_argument("--tolerances", type=float, nargs="*", default=[],
                        help="also the contact model at these solver tolerances, in the same rounds")
    parser.add_argument("--preconditioner", help="of the --tolerances rows (default: the spec's)")
    parser.add_argument("--preshear", type=float, default=0.0,
                        help="start every model from the default contact run's state at this strain (default 0: rest)")
    parser.add_argument("--rss-worker", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.rss_worker:
        rss_worker(args.rss_worker)
        return
    cost, iterations = per_particle(args.sizes, args.rounds, args.tolerances, args.preshear, args.preconditioner)
    print(f"\n{args.rounds} rounds, medians, CPU time; defaults (dt {BASE.dt}, tolerance {BASE.solver_tolerance:g}); "
          f"from {'strain ' + format(args.preshear, 'g') if args.preshear > 0 else 'rest'}\n")
    print("| N | mean-field ns/particle-step | vs N = 2500 | contact ns/particle-step | vs N = 2500 | contact / mean-field |")
    print("|---|---|---|---|---|---|")
    for n in args.sizes:
        mf, ct = cost[n, "mean-field"], cost[n, "contact"]
        print(f"| {n} | {mf:.1f} | {mf / cost[args.sizes[0], 'mean-field']:.2f} | {ct:.1f} | "
              f"{ct / cost[args.sizes[0], 'contact']:.2f} | {ct / mf:.2f} |")
    if args.tolerances:
        print(f"\n--tolerances rows under {args.preconditioner or BASE.preconditioner}; the first row of each N is "
              f"the default ({BASE.preconditioner})")
        print("\n| N | solver tolerance | CG iterations per step | contact ns/particle-step | contact / mean-field |")
        print("|---|---|---|---|---|")
        for n in args.sizes:
            mf = cost[n, "mean-field"]
            rows = [(f"{BASE.solver_tolerance:g} (default)", (n, "contact"))]
            rows += [(f"{t:g}", (n, f"contact {t:g}")) for t in args.tolerances]
            for label, key in rows:
                print(f"| {n} | {label} | {iterations[key]:.2f} | {cost[key]:.1f} | {cost[key] / mf:.2f} |")
    if args.rss:
        n = max(args.sizes)
        proc = subprocess.run([sys.executable, __file__, "--rss-worker", str(n)], capture_output=True, text=True,
                              check=True)
        code, before, after, size = map(int, proc.stdout.split()[-4:])
        print(f"\nsimulate, N = {n}, contact, 3 frames (exit {code}): peak RSS {after / 1024:.0f} MB "
              f"(before the command: {before / 1024:.0f} MB); file {size / 2**20:.1f} MB")


if __name__ == "__main__":
    main()
