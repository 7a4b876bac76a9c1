"""A short sheared run per dissipation model: the transient and size-resolved nonaffine motion.

    python benchmarks/physics_short_run.py [--n 2500] [--strain 1.0]

α = 10, φ = 0.93, durian law, γ̇ = 1e-4, the spec's default dt and tolerance, from the relaxed packing (seed 0) at
strain 0. Prints, per model: shear stress σ_xy and energy per particle averaged over
strain windows (the transient), and ⟨|Δr_NA|²⟩ over Δγ = 0.005 frames after γ = 0.2
for the smallest and the largest fifth of the disks (mean ± standard error over frames).
Δr_NA = Δu - Δγ·u_y x̂ with u the unwrapped position and u_y its value at the frame start.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_simulate import cached_packing, nonaffine_displacement  # noqa: E402

from polyshear.dynamics import Integrator, State, strain  # noqa: E402
from polyshear.spec import SimulationSpec  # noqa: E402


def run(model: str, n: int, total_strain: float):
    spec = SimulationSpec(n=n, dissipation=model, strain=max(total_strain, 0.3))
    radii, positions, box_length = cached_packing(SimulationSpec(n=n))
    integ = Integrator(spec, radii, box_length)
    state = State.at_rest(positions)
    frames = int(round(total_strain / spec.record_every))
    per_frame = spec.steps_per_frame
    small = radii <= np.quantile(radii, 0.2)
    large = radii >= np.quantile(radii, 0.8)
    rows, msd_small, msd_large = [], [], []
    start = time.perf_counter()
    for _ in range(frames):
        before = state.copy()
        integ.advance(state, per_frame)
        g = strain(spec, state)
        rows.append((g, integ.shear_stress(state), integ.potential_energy(state)))
        if strain(spec, before) >= 0.2 - 1e-12:
            d2 = np.sum(nonaffine_displacement(before, state, spec, box_length) ** 2, axis=1)
            msd_small.append(d2[small].mean())
            msd_large.append(d2[large].mean())
    seconds = time.perf_counter() - start
    return np.array(rows), np.array(msd_small), np.array(msd_large), seconds, radii


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=2500)
    parser.add_argument("--strain", type=float, default=1.0)
    args = parser.parse_args()
    edges = [0.0, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]
    edges = [e for e in edges if e <= args.strain + 1e-9]
    for model in ("mean-field", "contact"):
        rows, small, large, seconds, radii = run(model, args.n, args.strain)
        print(f"\n## {model}: N = {args.n}, alpha = 10, strain 0 -> {args.strain} ({seconds:.0f} s wall)")
        steady = rows[rows[:, 0] > 0.3]
        s_mean, e_mean = steady[:, 1].mean(), steady[:, 2].mean()
        print(f"steady state (strain > 0.3): sigma_xy = {s_mean:.3e} +- {steady[:, 1].std() / np.sqrt(len(steady)):.1e}"
              f" (frame std {steady[:, 1].std():.1e}), energy/particle = {e_mean:.3e}")
        print(f"{'strain window':>16} {'sigma_xy':>10} {'/steady':>8} {'energy':>10} {'/steady':>8}")
        for a, b in zip(edges[:-1], edges[1:]):
            sel = (rows[:, 0] > a + 1e-12) & (rows[:, 0] <= b + 1e-12)
            if sel.any():
                s, e = rows[sel, 1].mean(), rows[sel, 2].mean()
                print(f"{f'({a:g}, {b:g}]':>16} {s:>10.3e} {s / s_mean:>8.2f} {e:>10.3e} {e / e_mean:>8.2f}")
        r_small = radii[radii <= np.quantile(radii, 0.2)]
        r_large = radii[radii >= np.quantile(radii, 0.8)]
        print(f"<|dr_NA|^2> over dgamma = 0.005, {len(small)} frames after strain 0.2:")
        print(f"  smallest fifth (R {r_small.min():.2f}-{r_small.max():.2f}): {small.mean():.3e} +- {small.std() / np.sqrt(len(small)):.1e}")
        print(f"  largest fifth  (R {r_large.min():.2f}-{r_large.max():.2f}): {large.mean():.3e} +- {large.std() / np.sqrt(len(large)):.1e}")
        print(f"  ratio small/large: {small.mean() / large.mean():.2f}")


if __name__ == "__main__":
    main()
