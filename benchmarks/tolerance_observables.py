"""What the contact solve's tolerance does to the energy-balance observables, free of
sampling noise.

    python benchmarks/tolerance_observables.py TRAJECTORY.nc [--windows 60] [--tolerances 1e-3 3e-3 1e-2]

From ``--windows`` recorded states spread over a contact-model trajectory, each state's
w is taken from a tight solve (1e-12), one frame's steps are run at each tolerance, and at
the end `Integrator.observe` at that tolerance (warm-started from the run's own w, as a
run records it) is compared with a tight solve at the same state. Per observable the table
gives the mean change relative to the reference's mean with its paired standard error,
the rms change per sample, the statistical error of the whole trajectory's mean (10 strain
blocks of its recorded frames, relative) and the change as a fraction of that error
(docs/performance.md, "Tolerance").
"""

from __future__ import annotations

import argparse

import numpy as np

from polyshear.dynamics import Integrator, State
from polyshear.stats import block_jackknife
from polyshear.trajectory import open_trajectory, spec_of

FIELDS = ("input_power", "viscous_shear_stress", "dissipation_contact", "dissipation_drag")
TIGHT = 1e-12
BLOCKS = 10


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trajectory")
    parser.add_argument("--windows", type=int, default=60)
    parser.add_argument("--tolerances", type=float, nargs="+", default=[1e-3, 3e-3, 1e-2])
    parser.add_argument("--preconditioner", help="of the runs at the tolerances (default: the trajectory's)")
    args = parser.parse_args()
    ds = open_trajectory(args.trajectory)
    spec = spec_of(ds)
    if spec.dissipation != "contact":
        raise SystemExit("the tolerance is the contact model's: give a contact-model trajectory")
    L, radii = float(ds.attrs["box_length"]), np.asarray(ds["radius"].values, dtype=np.float64)
    tight = Integrator(spec.replace(solver_tolerance=TIGHT), radii, L)
    loose = spec.replace(preconditioner=args.preconditioner) if args.preconditioner else spec
    runs = {t: Integrator(loose.replace(solver_tolerance=t), radii, L) for t in args.tolerances}
    frames = np.unique(np.linspace(0, ds.sizes["frame"] - 2, args.windows).round().astype(int))
    got = {t: {k: [] for k in FIELDS} for t in args.tolerances}
    ref = {t: {k: [] for k in FIELDS} for t in args.tolerances}
    for f in frames:
        start = State(np.ascontiguousarray(ds["position"][f].values, dtype=np.float64),
                      np.ascontiguousarray(ds["image"][f].values, dtype=np.int64), np.zeros((spec.n, 2)),
                      int(ds["step"][f].values))
        start.nonaffine_velocity[:] = tight.nonaffine_velocity(start)[0]
        for t, integ in runs.items():
            state = start.copy()
            integ.advance(state, spec.steps_per_frame)
            mine, best = integ.observe(state), tight.observe(state)
            for k in FIELDS:
                got[t][k].append(getattr(mine, k))
                ref[t][k].append(getattr(best, k))
    print(f"\n{args.trajectory}: N = {spec.n}, alpha = {spec.alpha:g}, {spec.distribution}; {len(frames)} states, "
          f"one frame ({spec.steps_per_frame} steps) each at the tolerance ({loose.preconditioner}), then observe "
          f"against a {TIGHT:g} solve\n")
    run_error = {}
    for k in FIELDS:  # the recorded run's own error of its mean: 10 strain blocks of (sum, count)
        x = np.asarray(ds[k].values, dtype=np.float64)
        x = x[: x.size // BLOCKS * BLOCKS].reshape(BLOCKS, -1)
        blocks = np.stack([x.sum(1), np.full(BLOCKS, x.shape[1], dtype=np.float64)], axis=1)
        mean, error = block_jackknife(lambda t: t[0] / t[1], blocks.sum(0), blocks)
        run_error[k] = error / abs(mean)
    print("| tolerance | observable | mean change / mean (paired error) | rms change per sample | "
          "the run's error of its mean | change / run's error |")
    print("|---|---|---|---|---|---|")
    for t in args.tolerances:
        for k in FIELDS:
            a, b = np.array(got[t][k]), np.array(ref[t][k])
            d, scale = a - b, abs(b.mean())
            print(f"| {t:g} | {k} | {d.mean() / scale:+.1e} ({d.std(ddof=1) / np.sqrt(d.size) / scale:.1e}) | "
                  f"{np.sqrt(np.mean(d**2)) / scale:.1e} | {run_error[k]:.1e} | "
                  f"{abs(d.mean()) / scale / run_error[k]:.0%} |")


if __name__ == "__main__":
    main()
