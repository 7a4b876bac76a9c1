"""What bounds a Gauss–Seidel sweep: the store-to-load chains, or the loop's own work?

On the sheared state of `step_profile.py` (N = 2500 by default), the forward triangular
sweep of `polyshear.solve.gauss_seidel` (h_j += (r_i + h_i) / d_i over the contacts in list
order) is timed beside variants that keep its loads and stores but change one thing:

- **no chain**: the row's sum is read from another array, so no load waits on an earlier
  store (the same addresses, the same arithmetic, no dependency between contacts);
- **shuffled**: the contacts in a random order (wrong result; same work, other chains).

and the backward sweep as the solver walks it (the list from the end, gathering into g_i)
beside the transposed copy it replaced (grouped by j, walked from the end, scattering),
with the transpose's own cost; both must give the same bits. It also counts the levels of
the forward sweep's dependency graph (rows that could run side by side), and splits the
whole solve (`solve_gauss_seidel` from the step's warm start) into its set-up and its cost
per iteration by capping the iterations at 0, 1, 2 and 4 (tolerance 0: none stops early).
CPU time of this thread, rounds interleaved, medians; ratios are of the same round.

    python benchmarks/sweep_chains.py [--n 2500] [--rounds 9]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scale import BASE, tiled, tiles_for  # noqa: E402
from step_profile import _assemblies  # noqa: E402

from polyshear import box, neighbors  # noqa: E402
from polyshear import forces as forces_module  # noqa: E402
from polyshear.dynamics import Integrator, State  # noqa: E402
from polyshear.solve.gauss_seidel import solve_gauss_seidel  # noqa: E402


@numba.njit(cache=False)
def _forward(ci, cj, inverse, r, h, sums, reps):
    """h_j += (r_i + sums_i) / d_i over the contacts: ``sums`` is h (the solver's sweep) or
    another array (the same loop without its store-to-load dependency)."""
    for _ in range(reps):
        for k in range(h.shape[0]):
            h[k] = 0.0
        for c in range(ci.shape[0]):
            i = ci[c]
            a = inverse[i]
            v = r[i] + sums[i]
            h[cj[c]] += complex(v.real * a, v.imag * a)


@numba.njit(cache=False)
def _backward_walk(ci, cj, inverse, p, g, reps):
    """g_i += t_j walking (ci, cj) from the end: the list itself, or its copy grouped by j."""
    for _ in range(reps):
        for k in range(g.shape[0]):
            g[k] = 0.0
        for c in range(ci.shape[0] - 1, -1, -1):
            j = cj[c]
            a = inverse[j]
            v = p[j] + g[j]
            g[ci[c]] += complex(v.real * a, v.imag * a)


@numba.njit(cache=False)
def _transpose(ci, cj, n, counts, by_j_i, by_j_j):
    for k in range(n + 1):
        counts[k] = 0
    for c in range(cj.shape[0]):
        counts[cj[c] + 1] += 1
    for k in range(n):
        counts[k + 1] += counts[k]
    for c in range(cj.shape[0]):
        j = cj[c]
        slot = counts[j]
        counts[j] = slot + 1
        by_j_i[slot] = ci[c]
        by_j_j[slot] = j


@numba.njit(cache=False)
def _transposes(ci, cj, n, counts, by_j_i, by_j_j, reps):
    for _ in range(reps):
        _transpose(ci, cj, n, counts, by_j_i, by_j_j)


@numba.njit(cache=False)
def _levels(ci, cj, n):
    level = np.zeros(n, np.int64)
    for c in range(ci.shape[0]):
        level[cj[c]] = max(level[cj[c]], level[ci[c]] + 1)
    return level


@numba.njit(cache=False)
def _capped_solves(ci, cj, diag, rhs, w, warm, space, cap, reps):
    for _ in range(reps):
        w[:, :] = warm
        solve_gauss_seidel(ci, cj, diag, rhs, w, space, 0.0, cap)


def sheared_contacts(n: int):
    """The contacts (list order), the system and the warm start of a contact step on
    `step_profile.py`'s state, and the solver's workspace."""
    radii, positions, box_length = tiled(tiles_for(n))
    spec = BASE.replace(n=n)
    integ, state = Integrator(spec, radii, box_length), State.at_rest(positions)
    integ.advance(state, 400)
    shift = box.offset(state.step * spec.strain_per_step, box_length)
    st = integ._stepping
    row_start, partners = neighbors.build_kernel(state.positions, radii, st.rank, box_length, shift, st.skin)
    xy = np.ascontiguousarray(state.positions.T)
    space = integ._space
    ci, cj = np.empty(len(partners), np.uint32), np.empty(len(partners), np.uint32)
    m = _assemblies(1, xy[0], xy[1], neighbors.row_of_pairs(row_start), partners, integ._model, shift,
                    np.empty((5, forces_module.BLOCK)), space.diag, space.rhs, ci, cj)
    return ci[:m].copy(), cj[:m].copy(), space.diag.copy(), space.rhs.copy(), state.nonaffine_velocity.copy(), space


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2500)
    parser.add_argument("--rounds", type=int, default=9)
    args = parser.parse_args()
    ci, cj, diag, rhs, warm, space = sheared_contacts(args.n)
    n, m = diag.size, ci.size
    inverse = 1.0 / diag
    rng = np.random.default_rng(0)
    r, other = (rng.standard_normal(n) + 1j * rng.standard_normal(n) for _ in range(2))
    h = np.zeros(n, np.complex128)
    shuffled = rng.permutation(m)
    si, sj = ci[shuffled].copy(), cj[shuffled].copy()
    by_j_i, by_j_j, counts = np.empty_like(ci), np.empty_like(cj), np.zeros(n + 1, np.int64)
    _transpose(ci, cj, n, counts, by_j_i, by_j_j)
    g_walk, g_transposed = np.zeros(n, np.complex128), np.zeros(n, np.complex128)
    _backward_walk(ci, cj, inverse, r, g_walk, 1)
    _backward_walk(by_j_i, by_j_j, inverse, r, g_transposed, 1)
    same = np.array_equal(g_walk.view(np.int64), g_transposed.view(np.int64))
    reps = max(20, int(5e6 / m))
    cases = {
        "forward sweep, as the solver": lambda k: _forward(ci, cj, inverse, r, h, h, k),
        "forward, no chain (sum read from another array)": lambda k: _forward(ci, cj, inverse, r, h, other, k),
        "forward, contacts shuffled": lambda k: _forward(si, sj, inverse, r, h, h, k),
        "backward, the list walked from the end (the solver)": lambda k: _backward_walk(ci, cj, inverse, r, g_walk, k),
        "backward, over a transposed copy (before)": lambda k: _backward_walk(by_j_i, by_j_j, inverse, r, g_transposed, k),
        "the transpose itself (before; once per step)": lambda k: _transposes(ci, cj, n, counts, by_j_i, by_j_j, k),
    }
    w = np.empty_like(warm)
    caps = (0, 1, 2, 4)
    for cap in caps:
        cases[f"whole solve, at most {cap} iterations"] = (
            lambda k, cap=cap: _capped_solves(ci, cj, diag, rhs, w, warm, space, cap, max(1, k // 10)))
    for call in cases.values():
        call(1)
    times = {name: [] for name in cases}
    for k in range(args.rounds):
        names = list(cases) if k % 2 == 0 else list(reversed(cases))
        for name in names:
            start = time.thread_time()
            cases[name](reps)
            times[name].append((time.thread_time() - start) / (max(1, reps // 10) if "whole" in name else reps) * 1e6)
    base = np.array(times["forward sweep, as the solver"])
    back = np.array(times["backward, the list walked from the end (the solver)"])
    level = _levels(ci, cj, n)
    distance = np.searchsorted(ci, cj) - np.arange(m)  # contacts from a store to h_j to the first load of h_j
    print(f"N = {n}, {m} contacts; CPU time of one thread, {args.rounds} interleaved rounds, medians; "
          f"ratio: this / the solver's sweep (same direction) in the same round\n")
    print("| sweep | µs | ns per contact | ratio (range) |")
    print("|---|---|---|---|")
    for name, t in times.items():
        t = np.array(t)
        if name.startswith("whole"):
            continue
        ref = back if name.startswith("backward") or name.startswith("the transpose") else base
        ratio = t / ref
        print(f"| {name} | {statistics.median(t):.1f} | {statistics.median(t) * 1e3 / m:.2f} | "
              f"{np.median(ratio):.2f} ({ratio.min():.2f}-{ratio.max():.2f}) |")
    print(f"\nbackward walk and transposed sweep give the same bits: {same}")
    print(f"store of h_j to the first load of h_j: median {np.median(distance):.0f} contacts "
          f"(10 % under {np.percentile(distance, 10):.0f}, 90 % under {np.percentile(distance, 90):.0f})")
    print(f"forward sweep's dependency graph: {level.max() + 1} levels, {n / (level.max() + 1):.1f} rows per level")
    capped = [statistics.median(times[f"whole solve, at most {cap} iterations"]) for cap in caps]
    per_iteration = (capped[-1] - capped[1]) / (caps[-1] - caps[1])
    print(f"\nwhole solve capped at {', '.join(map(str, caps))} iterations: "
          f"{' / '.join(f'{t:.1f}' for t in capped)} µs: set-up {capped[0]:.1f} µs (r = b - A w, C^-1 r), "
          f"{per_iteration:.1f} µs per iteration (between 1 and {caps[-1]})")


if __name__ == "__main__":
    main()
