"""What dt, the solver tolerance, the preconditioner and the dissipation model do to the
outputs, measured free of sampling noise (`polyshear.paired`), and what each costs.

    python benchmarks/paired_windows.py [TRAJECTORY.nc] [--windows 30] [--only tolerance]
        [--tolerances 1e-6 1e-3 3e-3 1e-2]
    python benchmarks/paired_windows.py TRAJECTORY.nc --preset-step alpha10 [--against OLD.nc]

Without a trajectory, one is simulated first (α = 10, N = 2500, φ = 0.93, γ̇ = 1e-4,
strain 0.7 after the 0.2 transient, the spec's dt 0.4 and tolerance 1e-3; ~2 min). From ``--windows``
recorded states spread over it, every variant re-runs one window (Δγ = 0.005); per
variant the table gives the cost per unit strain relative to dt 0.4 at
tolerance 1e-6, CG iterations per step, and the rms over the radius bins of
the change of ⟨Δr²_NA⟩(R) (relative) and of ⟨A₂,far⟩(R) (absolute) against the knob's
reference, each beside its paired jackknife error. The last line scales the
reference's own statistical errors of ⟨Δr²_NA⟩(R) and ⟨A₂,far⟩ to a full paper run
(1960 windows): a change far below them cannot move R*. ``--tolerances`` replaces the
tolerance knob's values (the first is its reference); ``--only`` runs the named knobs.

``--preset-step SYSTEM`` runs instead the paper preset's own ``paired`` step for that system
(`polyshear.paper.trade.paired_variants`, the preset's windows and analysis settings) on a
trajectory of that preset and prints its wall time and the rows of ``trade.md``'s paired
table; ``--against`` an earlier run's output of that step (``cache/paired/KEY.nc``) adds
each shared row's relative change.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from polyshear.analysis import AnalysisOptions, keywords
from polyshear.paired import paired_windows
from polyshear.simulate import run_simulation
from polyshear.spec import SimulationSpec
from polyshear.trajectory import open_trajectory

PAPER_WINDOWS = 1960
TOLERANCES = (1e-10, 1e-6, 1e-5, 1e-4, 5e-4, 1e-3)


def tolerance_knob(values) -> dict:
    return {f"tol {v:g}": {"dt": 0.4, "solver_tolerance": v} for v in values}


KNOBS = {
    "dt (tolerance 1e-6)": {f"dt {v:g}": {"dt": v, "solver_tolerance": 1e-6} for v in (0.05, 0.1, 0.2, 0.4, 0.8)},
    "tolerance (dt 0.4)": tolerance_knob(TOLERANCES),
    "preconditioner (dt 0.4)": {f"{p} {v:g}": {"dt": 0.4, "solver_tolerance": v, "preconditioner": p}
                                for p in ("gauss-seidel", "two-level", "jacobi") for v in (1e-6, 1e-3)},
    "dissipation (dt 0.4)": {"contact 1e-6": {"dt": 0.4, "solver_tolerance": 1e-6},
                             "contact 1e-3": {"dt": 0.4, "solver_tolerance": 1e-3},
                             "mean-field": {"dt": 0.4, "dissipation": "mean-field"}},
}


def rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.nanmean(a**2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trajectory", nargs="?")
    parser.add_argument("--windows", type=int, default=30)
    parser.add_argument("--only", nargs="+", choices=[k.split()[0] for k in KNOBS], help="run only these knobs")
    parser.add_argument("--tolerances", type=float, nargs="+", help="the tolerance knob's values, its reference first")
    parser.add_argument("--preset-step", metavar="SYSTEM", help="the paper preset's paired step for SYSTEM")
    parser.add_argument("--against", help="--preset-step: an earlier output of the step, to compare rows with")
    args = parser.parse_args()
    if args.preset_step:
        return preset_step(args.trajectory, args.preset_step, args.against)
    knobs = dict(KNOBS)
    if args.tolerances:
        knobs["tolerance (dt 0.4)"] = tolerance_knob(args.tolerances)
    if args.only:
        knobs = {k: v for k, v in knobs.items() if k.split()[0] in args.only}
    if args.trajectory:
        ds = open_trajectory(args.trajectory)
    else:
        spec = SimulationSpec(strain=0.9)
        path = Path(tempfile.mkdtemp()) / "paired_source.nc"
        print(f"simulating {spec.n} disks, alpha = {spec.alpha:g}, to strain {spec.strain:g} ...", flush=True)
        ds = open_trajectory(run_simulation(spec, path, progress=True))
    # analyze's defaults in this box (r_max and far_max at most L/2)
    options, _ = keywords.resolve(AnalysisOptions(), float(ds.attrs["box_length"]), {})
    print(f"\ntrajectory: N = {ds.sizes['particle']}, alpha = {ds.attrs['alpha']:g}, rate {ds.attrs['strain_rate']:g}, "
          f"{ds.sizes['frame']} frames; {args.windows} paired windows of strain {options.window:g}")
    default_cost = None
    for knob, variants in knobs.items():
        out = paired_windows(ds, variants, n_windows=args.windows, options=options)
        per_strain = out["seconds_per_window"].values / options.window
        if default_cost is None:  # the first table's dt 0.4, or its reference
            base = "dt 0.4" if "dt 0.4" in variants else next(iter(variants))
            default_cost = per_strain[list(variants).index(base)] * 1.0
        print(f"\n## {knob}: changes against {out.attrs['reference']}")
        print(f"{'variant':>16} {'cost':>6} {'CG it':>6} {'dmsd rel':>9} {'(err)':>8} {'dA2far':>9} {'(err)':>8} "
              f"{'R*':>12}")
        for k, name in enumerate(out["variant"].values):
            v = out.sel(variant=name)
            print(f"{name:>16} {per_strain[k] / default_cost:6.2f} {float(v['solver_iterations']):6.2f} "
                  f"{rms(v['msd_change']):9.1e} {rms(v['msd_change_error']):8.1e} "
                  f"{rms(v['a2_far_change']):9.1e} {rms(v['a2_far_change_error']):8.1e} "
                  f"{float(v['rstar']):6.2f}±{float(v['rstar_error']):4.2f}")
        ref = out.isel(variant=0)
        scale = np.sqrt(out.attrs["n_windows"] / PAPER_WINDOWS)
        print(f"(statistical errors in a full paper run, scaled from these windows: <dr2_NA> "
              f"{rms(ref['msd_error'] / ref['msd']) * scale:.1e} relative, <A2,far> {rms(ref['a2_far_error']) * scale:.1e})")
    print(f"\ncost: wall seconds per unit strain relative to the first table's {base}")


def preset_step(trajectory: str, system: str, against: str | None) -> None:
    import time

    import xarray as xr

    from polyshear.paper import presets, steps, trade

    settings = presets.resolve("paper", [])
    step = steps.analysis(settings, "paired", system, {"variants": trade.paired_variants(settings),
                                                         "n_windows": settings.paired_windows})
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "paired.nc"
        start = time.perf_counter()
        steps.paired(step.params, [trajectory], out)
        print(f"the paper preset's paired step, {system}: {time.perf_counter() - start:.1f} s wall")
        with xr.open_dataset(out) as ds:
            table = trade.paired_table(ds.load())
    old = {}
    if against:
        with xr.open_dataset(against) as ds:
            old = {r["variant"]: r for r in trade.paired_table(ds.load())["rows"]}
    keys = ("msd_change", "msd_change_error", "a2_far_change", "a2_far_change_error")
    print(f"run's errors: <dr2_NA> {table['run_msd_error']:.3e} relative, <A2,far> {table['run_a2_far_error']:.3e}")
    print("| row | cost / reference | CG it / step | d<dr2_NA> (err) | d<A2,far> (err) | against the earlier run |")
    print("|---|---|---|---|---|---|")
    for r in table["rows"]:
        was = old.get(r["variant"])
        moved = "" if was is None or r["variant"] == "reference" else ", ".join(
            f"{k} {100 * (r[k] / was[k] - 1):+.2f} %" for k in keys if was[k])
        print(f"| {r['variant']} | {r['cost_relative']:.4f} | {r['solver_iterations']:.2f} | "
              f"{r['msd_change']:.2e} ({r['msd_change_error']:.2e}) | "
              f"{r['a2_far_change']:.2e} ({r['a2_far_change_error']:.2e}) | {moved} |")


if __name__ == "__main__":
    main()
