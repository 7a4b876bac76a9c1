"""What the time step does to the outputs, free of sampling noise: paired windows of the flow fields and the energy balance.

Two tables per trajectory. The first is `polyshear.paired` at the paper preset's analysis
settings: the change of ⟨Δr²_NA⟩(R) (relative) and ⟨A₂,far⟩(R) (rms over the radius bins)
against the reference, with the paired error. The second does the same for what a run
records at every frame (potential energy, contact shear stress, input power, contact and
drag dissipation), which the dissipation numbers of the paper preset average. From ``--windows`` frames spread over a
trajectory (the states as `polyshear.paired` builds them),
every setting runs one frame interval and observes the state it reaches; the table gives
each setting's mean change against the reference, relative to the reference's mean, with
the paired error (the standard error of the per-window differences).

    python benchmarks/dt_bias.py RUN.nc [RUN.nc ...] [--windows 30] [--dt 0.4,0.8]

For scale, set the changes against one paper-preset run's statistical errors (its
`trade.md` and `numbers.md`). The results, with those errors beside them: docs/paper.md,
"The paper preset's time step".
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr

from polyshear.dynamics import Integrator, strain as state_strain
from polyshear.paired import WARM_START_TOLERANCE, paired_windows, recorded_state, variant_start
from polyshear.paper import presets
from polyshear.paper.steps import analysis_options
from polyshear.trajectory import spec_of

REFERENCE = {"dt": 0.05, "solver_tolerance": 1e-6}  # the paired windows' reference (polyshear.paper.trade)


def observe_windows(ds: xr.Dataset, settings: dict, n_windows: int) -> tuple[dict, tuple]:
    """Per setting, the observables (n_windows, K) one frame interval after each start frame."""
    spec = spec_of(ds)
    length = float(ds.attrs["box_length"])
    radii = ds["radius"].values.astype(np.float64)
    specs = {name: spec.replace(**changes) for name, changes in settings.items()}
    integrators = {name: Integrator(v, radii, length) for name, v in specs.items()}
    tight = Integrator(spec.replace(solver_tolerance=WARM_START_TOLERANCE), radii, length)
    out = {name: [] for name in specs}
    for f in np.linspace(0, ds.sizes["frame"] - 2, n_windows).astype(int):
        start = recorded_state(ds, f, spec, tight)
        strain = state_strain(spec, start)
        for name, v in specs.items():
            state = variant_start(start, strain, v)
            seen = integrators[name].advance(state, int(round(spec.record_every / v.strain_per_step)), observe=True)
            out[name].append(np.array(seen, dtype=np.float64))
    return {name: np.array(rows) for name, rows in out.items()}, seen._fields


def flow_field_changes(ds: xr.Dataset, settings: dict, n_windows: int) -> xr.Dataset:
    """`polyshear.paired` of ``settings`` (contact model) at the paper preset's analysis options."""
    options = analysis_options(presets.resolve("paper").to_dict(), ds.attrs["distribution"], float(ds.attrs["alpha"]))
    variants = {name: {**changes, "dissipation": "contact"} for name, changes in settings.items()}
    return paired_windows(ds, variants, n_windows=n_windows, options=options).load()


def _rms(x) -> float:
    return float(np.sqrt(np.nanmean(np.asarray(x) ** 2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="contact-model trajectories (e.g. a --preset paper cache's)")
    parser.add_argument("--windows", type=int, default=30)
    parser.add_argument("--dt", default="0.4,0.8", help="time steps compared with the reference (tolerance 1e-3)")
    args = parser.parse_args()
    settings = {"reference": REFERENCE}
    settings.update({f"dt={float(v):g}": {"dt": float(v), "solver_tolerance": 1e-3} for v in args.dt.split(",")})
    print(f"Paired windows: {args.windows} windows per run, reference dt {REFERENCE['dt']} at tolerance "
          f"{REFERENCE['solver_tolerance']:g}; the flow fields' changes (rms over the radius bins), then the energy "
          "balance's, relative to the reference's mean; paired errors in brackets\n")
    for path in args.runs:
        with xr.open_dataset(path) as ds:
            label = f"{ds.attrs['distribution']} α = {float(ds.attrs['alpha']):g}, N = {ds.sizes['particle']}"
            values, names = observe_windows(ds, settings, args.windows)
            fields = flow_field_changes(ds, settings, args.windows)
        ref = values["reference"]
        print(f"{path.name} ({label})\n")
        print("| setting | CG it / step | ms per window | Δ⟨Δr²_NA⟩(R) rel | Δ⟨A₂,far⟩(R) |")
        print("|---|---|---|---|---|")
        for setting in settings:
            r = fields.sel(variant=setting)
            print(f"| {setting} | {float(r['solver_iterations']):.2f} | {1e3 * float(r['seconds_per_window']):.1f} "
                  f"| {_rms(r['msd_change']):.2e} ({_rms(r['msd_change_error']):.1e}) "
                  f"| {_rms(r['a2_far_change']):.2e} ({_rms(r['a2_far_change_error']):.1e}) |")
        print()
        print("| observable | " + " | ".join(n for n in settings if n != "reference") + " |")
        print("|---|" + "---|" * (len(settings) - 1))
        for k, name in enumerate(names):
            mean = ref[:, k].mean()
            cells = []
            for setting in (n for n in settings if n != "reference"):
                d = values[setting][:, k] - ref[:, k]
                cells.append(f"{d.mean() / mean:+.2e} ({d.std(ddof=1) / np.sqrt(len(d)) / abs(mean):.1e})")
            print(f"| {name} | " + " | ".join(cells) + " |")
        print()


if __name__ == "__main__":
    main()
