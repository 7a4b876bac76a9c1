"""What crash-safe writing costs next to the physics, per frame, at paper scale.

For each N: the median wall time of one frame's worth of integration (``steps_per_frame``
steps, the paper's γ̇ = 1e-4, dt = 0.1, record_every = 0.005) for each dissipation
model, beside the median cost of committing one sample to the partial run (sample file
+ checkpoint, each written to a temporary file, fsynced and renamed; the worst case,
``--checkpoint-every 0``), and the cost per frame of writing the finished NetCDF4 file
from the partial run.

Then whole runs (`run_simulation`, mean-field, N = 2500, strain 0.4: packing, 81
samples, final file) with a commit after every sample beside the default grouped
commits (``checkpoint_every`` = 1 s), alternating, medians.

    python benchmarks/writer_overhead.py [--n 2500 10000] [--frames 200] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from polyshear import simulate, trajectory
from polyshear.dynamics import Integrator, State
from polyshear.packing import jammed_packing
from polyshear.spec import SimulationSpec


def physics_per_frame(spec: SimulationSpec, radii, positions, box_length, repeats: int) -> float:
    integrator, state = Integrator(spec, radii, box_length), State.at_rest(positions)
    integrator.advance(state, spec.steps_per_frame)  # compile and settle the warm start
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        integrator.advance(state, spec.steps_per_frame)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def writing_per_frame(spec: SimulationSpec, radii, positions, box_length, frames: int) -> tuple[float, float]:
    """(median commit time per sample, final-file time per frame) for ``frames`` frames."""
    spec = spec.replace(strain=spec.transient + (frames - 1) * spec.record_every)
    images, velocities = np.zeros(positions.shape, dtype=np.int64), np.zeros_like(positions)
    with tempfile.TemporaryDirectory(dir=".") as folder:
        run = trajectory.PartialRun(Path(folder) / "t.nc")
        run.lock()
        run.start(spec, radii, positions, box_length)
        commits = []
        for i in range(frames):
            moved = positions + 1e-3 * i
            start = time.perf_counter()
            run.commit({i: dict(step=np.int64(i), potential_energy=np.float64(i), shear_stress=np.float64(i),
                                position=moved, image=images)},
                       dict(positions=moved, images=images, velocities=velocities, step=np.int64(i)))
            commits.append(time.perf_counter() - start)
        start = time.perf_counter()
        run.finish(spec, list(range(frames)), list(range(frames)))
        final = (time.perf_counter() - start) / frames
    return statistics.median(commits), final


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[2500, 10000])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"{'N':>6} {'model':>10} {'physics ms/frame':>17} {'commit ms/frame':>16} {'commit/physics':>15} "
          f"{'final ms/frame':>15}")
    for n in args.n:
        spec = SimulationSpec(n=n)
        radii, positions, box_length = jammed_packing(spec)
        commit, final = writing_per_frame(spec, radii, positions, box_length, args.frames)
        for model in ("mean-field", "contact"):
            physics = physics_per_frame(spec.replace(dissipation=model), radii, positions, box_length,
                                        args.repeats if model == "mean-field" else max(1, args.repeats // 2))
            print(f"{n:>6} {model:>10} {physics * 1e3:>17.1f} {commit * 1e3:>16.2f} {commit / physics:>14.1%} "
                  f"{final * 1e3:>15.2f}")
    print()
    spec = SimulationSpec(dissipation="mean-field", strain=0.4)
    walls = {0.0: [], simulate.CHECKPOINT_EVERY: []}
    with tempfile.TemporaryDirectory(dir=".") as folder:
        for repeat in range(max(1, args.repeats // 2)):
            for every in walls:
                out = Path(folder) / f"run-{repeat}-{every}.nc"
                start = time.perf_counter()
                simulate.run_simulation(spec, out, progress=False, checkpoint_every=every)
                walls[every].append(time.perf_counter() - start)
    base = statistics.median(walls[simulate.CHECKPOINT_EVERY])
    print(f"{'checkpoint_every s':>18} {'run wall s':>11} {'vs default':>11}")
    for every, times in walls.items():
        print(f"{every:>18g} {statistics.median(times):>11.2f} {statistics.median(times) / base:>10.2f}x")


if __name__ == "__main__":
    main()
