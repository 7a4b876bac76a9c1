"""Step cost against the order of the disks in memory: as packed, or along a space-filling curve.

The same relaxed packing (α = 10, φ = 0.93, durian; N = 2500 tiled k × k as in
`scale.py`) with its disks relabelled in Hilbert-curve order of their cells (cells of side
about 2 <R>): the same physical system, so only where each disk's data sit in memory
changes. Neighbours then sit close in memory, and the scatters and gathers of the force
pass and of the solve's sweeps hit cache lines already loaded. The symmetric Gauss–Seidel
preconditioner follows the disk order, so its iteration count can change too: it is printed
beside the times. For each N and model: a warm-up (compilation, and the shear starting from
rest), then rounds that time one chunk per order and model in turn (CPU time of this thread),
medians.

    python benchmarks/disk_order.py [--sizes 2500 40000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scale import BASE, tiled, tiles_for  # noqa: E402

from polyshear import neighbors  # noqa: E402
from polyshear.dynamics import Integrator, State  # noqa: E402


def hilbert_index(ix: np.ndarray, iy: np.ndarray, order: int) -> np.ndarray:
    """Position along the Hilbert curve of cells (ix, iy) in a 2**order square."""
    ix, iy, d = ix.astype(np.int64).copy(), iy.astype(np.int64).copy(), np.zeros(len(ix), dtype=np.int64)
    side = 1 << order
    s = side >> 1
    while s > 0:
        rx = (ix & s) > 0
        ry = (iy & s) > 0
        d += s * s * ((3 * rx) ^ ry)
        # rotate the quadrant so that the curve inside it is the standard one
        flip = ~ry
        swap_x = np.where(flip & rx, side - 1 - ix, ix)
        swap_y = np.where(flip & rx, side - 1 - iy, iy)
        ix, iy = np.where(flip, swap_y, swap_x), np.where(flip, swap_x, swap_y)
        s >>= 1
    return d


def curve_order(positions: np.ndarray, box_length: float, cell: float = 2.0) -> np.ndarray:
    """The permutation that puts the disks in Hilbert order of their cells (stable inside a cell)."""
    cells = max(1, int(box_length / cell))
    order = max(1, int(np.ceil(np.log2(cells))))
    ij = np.minimum((positions / box_length * cells).astype(np.int64), cells - 1)
    return np.argsort(hilbert_index(ij[:, 0], ij[:, 1], order), kind="stable")


def index_distance(radii, positions, box_length) -> float:
    """Median |i - j| over the listed pairs: how close neighbours sit in memory."""
    row_start, partners = neighbors.build(positions, radii, box_length, 0.0, 0.3)[:2]
    rows = np.repeat(np.arange(len(radii)), np.diff(row_start))
    return float(np.median(np.abs(rows - partners.astype(np.int64))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2500, 40000])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    runs, distance = {}, {}
    for n in args.sizes:
        radii, positions, box_length = tiled(tiles_for(n))
        perm = curve_order(positions, box_length)
        for name, (r, p) in {"as packed": (radii, positions), "Hilbert": (radii[perm], positions[perm])}.items():
            distance[n, name] = index_distance(r, p, box_length)
            for model in ("mean-field", "contact"):
                spec = BASE.replace(n=n, dissipation=model)
                integ, state = Integrator(spec, r, box_length), State.at_rest(np.ascontiguousarray(p))
                integ.advance(state, 400)  # compile, leave the start from rest
                steps = max(200, int(2e8 / n / (4 if model == "contact" else 1) / 40))
                runs[n, name, model] = dict(integ=integ, state=state, steps=steps, times=[], iterations=[])
    for k in range(args.rounds):
        keys = list(runs) if k % 2 == 0 else list(runs)[::-1]
        for key in keys:
            run = runs[key]
            start = time.thread_time()
            run["integ"].advance(run["state"], run["steps"])
            run["times"].append((time.thread_time() - start) / run["steps"] * 1e6)
            run["iterations"].append(run["integ"].solver_iterations / run["steps"])
        print(f"  round {k + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    print(f"\n{args.rounds} rounds, medians, CPU time of one thread; defaults (dt {BASE.dt}, tolerance "
          f"{BASE.solver_tolerance:g}); the two orders advance separately, so their states differ by the rounds\n")
    print("| N | order | median abs(i - j) of listed pairs | mean-field µs/step | contact µs/step | contact GS it/step | contact / mean-field | "
          "mean-field, packed / Hilbert | contact, packed / Hilbert |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        med = {key: statistics.median(run["times"]) for key, run in runs.items() if key[0] == n}
        for name in ("as packed", "Hilbert"):
            mf, ct = med[n, name, "mean-field"], med[n, name, "contact"]
            it = statistics.median(runs[n, name, "contact"]["iterations"])
            speed = ("", "") if name == "as packed" else (
                f"{med[n, 'as packed', 'mean-field'] / mf:.2f}", f"{med[n, 'as packed', 'contact'] / ct:.2f}")
            print(f"| {n} | {name} | {distance[n, name]:g} | {mf:.1f} | {ct:.1f} | {it:.2f} | {ct / mf:.2f} | {speed[0]} | {speed[1]} |")


if __name__ == "__main__":
    main()
