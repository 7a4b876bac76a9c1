"""What recording a sample costs next to the frame of steps it follows (docs/dissipation.md).

Per model, N = 2500, α = 10, φ = 0.93, the spec's defaults: CPU time (this thread) of one
frame of integration (``steps_per_frame`` steps), of the recording before the energy
balance (``potential_energy`` + ``shear_stress``, a neighbour build each) and of
``Integrator.observe`` (one build, the velocity solve, the balance), interleaved round by
round, medians.

    python benchmarks/observe_cost.py [--n 2500] [--rounds 15]
"""

from __future__ import annotations

import argparse
import statistics
import time

from polyshear.dynamics import Integrator, State
from polyshear.packing import jammed_packing
from polyshear.spec import SimulationSpec


def cpu(call):
    start = time.thread_time()
    call()
    return time.thread_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2500)
    parser.add_argument("--rounds", type=int, default=15)
    args = parser.parse_args()
    print("| model | frame of steps (ms) | energy + stress (ms, % of frame) | observe (ms, % of frame) |")
    print("|---|---|---|---|")
    for model in ("contact", "mean-field"):
        spec = SimulationSpec(n=args.n, alpha=10.0, dissipation=model, seed=1)
        radii, positions, box_length = jammed_packing(spec)
        integ = Integrator(spec, radii, box_length)
        state = State.at_rest(positions)
        integ.advance(state, 2 * spec.steps_per_frame)  # compile, leave the rest state
        integ.observe(state)
        frame, old, new = [], [], []
        for _ in range(args.rounds):
            frame.append(cpu(lambda: integ.advance(state, spec.steps_per_frame)))
            old.append(cpu(lambda: (integ.potential_energy(state), integ.shear_stress(state))))
            new.append(cpu(lambda: integ.observe(state)))
        f, o, n = (1e3 * statistics.median(x) for x in (frame, old, new))
        print(f"| {model} | {f:.1f} | {o:.2f} ({100 * o / f:.1f} %) | {n:.2f} ({100 * n / f:.1f} %) |")


if __name__ == "__main__":
    main()
