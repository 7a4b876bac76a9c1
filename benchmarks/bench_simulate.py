"""Simulator speed, side by side with LAMMPS, and the solver / step-size trade-offs.

    LD_LIBRARY_PATH=/work/venv/lib python benchmarks/bench_simulate.py [--quick] [--no-lammps]

Tables (medians of repeated timed chunks, after a warm-up that includes compilation):
1. µs per step and ns per particle-step, N = 1000 ... 40 000, α = 10, φ = 0.93, both
   dissipation models (durian law); per-particle cost relative to N = 2500 and the
   contact / mean-field ratio.
2. polyshear mean-field + harmonic against LAMMPS on the same relaxed N = 2500 packing
   (benchmarks/lammps_peer.py), with a check that both follow the same trajectory.
3. Projected wall time of one paper-scale run (N = 2500, strain 10, dt = 0.1).
4. Contact solve: warm start, Jacobi preconditioner and tolerance, each switched alone.
5. Largest stable dt per model (short runs at doubling dt until UnstableError).
Packings are cached in /tmp (they are deterministic from the spec).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from polyshear import packing
from polyshear.dynamics import Integrator, State, UnstableError
from polyshear.spec import SimulationSpec

CACHE = Path("/tmp/polyshear_bench_packings")


def cached_packing(spec: SimulationSpec):
    CACHE.mkdir(exist_ok=True)
    path = CACHE / f"n{spec.n}_a{spec.alpha}_phi{spec.phi}_{spec.contact_law}_s{spec.seed}.npz"
    if path.exists():
        d = np.load(path)
        return d["radii"], d["positions"], float(d["box_length"])
    start = time.perf_counter()
    radii, positions, box_length = packing.jammed_packing(spec)
    print(f"  (packed N={spec.n} {spec.contact_law} in {time.perf_counter() - start:.1f} s)", flush=True)
    np.savez(path, radii=radii, positions=positions, box_length=box_length)
    return radii, positions, box_length


def time_steps(integ: Integrator, state: State, seconds: float = 0.25, repeats: int = 7):
    """Median seconds per step over ``repeats`` chunks of about ``seconds`` each; CG iterations per step."""
    integ.advance(state, 5)  # compile / warm up
    t = time.perf_counter()
    integ.advance(state, 20)
    per_step = max((time.perf_counter() - t) / 20, 1e-7)
    chunk = max(10, int(seconds / per_step))
    samples, iterations = [], 0
    for _ in range(repeats):
        t = time.perf_counter()
        integ.advance(state, chunk)
        samples.append((time.perf_counter() - t) / chunk)
        iterations += integ.solver_iterations
    return float(np.median(samples)), iterations / (repeats * chunk)


def scaling_table(sizes, models=("mean-field", "contact")):
    print("\n## 1. cost per step, alpha = 10, phi = 0.93, durian law, dt = 0.1")
    print(f"{'N':>7} {'model':>11} {'us/step':>10} {'ns/particle-step':>17} {'vs N=2500':>10} {'contact/mf':>11} {'CG it/step':>11}")
    rows = {}
    for n in sizes:
        spec = SimulationSpec(n=n)
        radii, positions, box_length = cached_packing(spec)
        for model in models:
            integ = Integrator(spec.replace(dissipation=model), radii, box_length)
            sec, its = time_steps(integ, State.at_rest(positions), seconds=0.3 if model == "mean-field" else 0.6,
                                  repeats=7 if n <= 10_000 else 5)
            rows[n, model] = (sec, its)
    for n in sizes:
        for model in models:
            sec, its = rows[n, model]
            per = sec / n
            ref = rows[2500, model][0] / 2500 if (2500, model) in rows else float("nan")
            ratio = sec / rows[n, "mean-field"][0] if model == "contact" and (n, "mean-field") in rows else float("nan")
            print(f"{n:>7} {model:>11} {sec * 1e6:>10.1f} {per * 1e9:>17.2f} {per / ref:>10.2f} {ratio:>11.2f} {its:>11.1f}")
    return rows


def lammps_table(steps: int):
    print("\n## 2. mean-field + harmonic vs LAMMPS, N = 2500, alpha = 10, phi = 0.93, dt = 0.1, rate 1e-4")
    sys.path.insert(0, str(Path(__file__).parent))
    import lammps_peer

    spec = SimulationSpec(n=2500, dissipation="mean-field", contact_law="harmonic")
    radii, positions, box_length = cached_packing(spec)
    ours, theirs = [], []
    for _ in range(3):  # interleaved, so both see the same machine load
        ours.append(time_steps(Integrator(spec, radii, box_length), State.at_rest(positions), repeats=3)[0])
        theirs.append(lammps_peer.run_lammps(radii, positions, box_length, steps)[0])
    a, b = float(np.median(ours)), float(np.median(theirs))
    print(f"{'code':>10} {'us/step':>10}")
    print(f"{'polyshear':>10} {a * 1e6:>10.1f}")
    print(f"{'LAMMPS':>10} {b * 1e6:>10.1f}")
    print(f"LAMMPS / polyshear = {b / a:.1f}x")
    check = lammps_peer.trajectory_difference(radii, positions, box_length, 2000)
    print("same system? after 2000 steps: max |r_polyshear - r_LAMMPS| = {max_difference:.2e}, rms {rms_difference:.2e};"
          " rms nonaffine displacement {rms_nonaffine:.2e} (max {max_nonaffine:.2e}); LAMMPS tilt {lammps_tilt:.6f},"
          " polyshear offset {polyshear_offset:.6f}".format(**check))
    return a, b


def paper_run_table(rows):
    print("\n## 3. projected wall time of one paper-scale run (N = 2500, strain 10, rate 1e-4, dt = 0.1)")
    spec = SimulationSpec(n=2500)
    steps = round(spec.strain / spec.strain_per_step)
    for model in ("mean-field", "contact"):
        if (2500, model) in rows:
            sec = rows[2500, model][0]
            print(f"{model:>11}: {steps} steps x {sec * 1e6:.1f} us = {steps * sec / 60:.1f} min")


def solver_table(n: int):
    print(f"\n## 4. contact solve, N = {n}, alpha = 10: what each choice buys (one switched at a time)")
    spec = SimulationSpec(n=n, dissipation="contact")
    radii, positions, box_length = cached_packing(spec.replace(dissipation="mean-field"))
    # start from a state already sheared a little, so that the warm start is realistic
    state = State.at_rest(positions)
    Integrator(spec, radii, box_length).advance(state, 200)
    print(f"{'variant':>34} {'CG it/step':>11} {'us/step':>10}")
    variants = [("default (warm, Jacobi, tol 1e-6)", {}, True, True),
                ("cold start (w0 = 0)", {}, False, True),
                ("no preconditioner", {}, True, False),
                ("tol 1e-4", {"solver_tolerance": 1e-4}, True, True),
                ("tol 1e-8", {"solver_tolerance": 1e-8}, True, True),
                ("b0/b = 0.1", {"background_drag": 0.1}, True, True),
                ("b0/b = 0.001", {"background_drag": 0.001}, True, True)]
    for name, changes, warm, jacobi in variants:
        integ = Integrator(spec.replace(**changes), radii, box_length)
        integ.warm_start, integ.jacobi = warm, jacobi
        sec, its = time_steps(integ, state.copy(), seconds=0.4, repeats=3)
        print(f"{name:>34} {its:>11.1f} {sec * 1e6:>10.1f}")


def stable_dt_table(n: int, steps: int):
    print(f"\n## 5. largest stable dt, N = {n}, alpha = 10, durian law ({steps} steps from a relaxed packing, rate 1e-4)")
    radii, positions, box_length = cached_packing(SimulationSpec(n=n))
    for model in ("mean-field", "contact"):
        results = []
        for dt in (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0):
            spec = SimulationSpec(n=n, dissipation=model, dt=dt, record_every=1e-4 * dt * 1000)
            integ = Integrator(spec, radii, box_length)
            state = State.at_rest(positions)
            try:
                integ.advance(state, steps)
                results.append(f"{dt:g}: ok")
            except UnstableError:
                results.append(f"{dt:g}: unstable at step {state.step}")
                break
        print(f"{model:>11}: " + "; ".join(results))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="N = 1000, 2500 only")
    parser.add_argument("--no-lammps", action="store_true")
    parser.add_argument("--only", choices=["scaling", "lammps", "solver", "dt"], nargs="*")
    args = parser.parse_args()
    only = set(args.only or ["scaling", "lammps", "solver", "dt"])
    sizes = [1000, 2500] if args.quick else [1000, 2500, 10_000, 40_000]
    print(f"polyshear simulator benchmark, {time.strftime('%Y-%m-%d %H:%M')} UTC, {os.cpu_count()} cores (1 used)")
    rows = scaling_table(sizes) if "scaling" in only else {}
    if "lammps" in only and not args.no_lammps:
        lammps_table(steps=1000)
    paper_run_table(rows)
    if "solver" in only:
        solver_table(2500)
    if "dt" in only:
        stable_dt_table(1000, 3000)


if __name__ == "__main__":
    main()
