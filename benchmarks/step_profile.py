"""Where one contact step's time goes, part by part, beside a floor for each part.

On a sheared state (the relaxed packing, α = 10, φ = 0.93, tiled to N = 40 000, after
400 contact steps at the defaults), each part of `polyshear.step_loop.advance_kernel`'s
contact step is run on its own, repeated inside one jitted loop (no Python call per
repetition), CPU time of this thread, median of rounds:

- list build (`neighbors.build_kernel` + `row_of_pairs`), per step = per build / steps
  per build (the builds of the warm-up run);
- force + system assembly (`solve.contact_system`);
- the solve (`solve_gauss_seidel` from the step's warm start, its iterations beside it);
- the move with its checks (`motion.move_checked`);
- the Lees–Edwards bookkeeping and rebuild bound (offset, image crossing, `motion.largest`).

Floors, from the work each part must do at rates measured in the same run: streaming
bandwidth (a triad over arrays beyond the caches, and one inside L2), and a vectorised
pair kernel (minimum image, sqrt, division per pair, in L1) for the per-pair arithmetic.
A part's floor is its bytes at the matching bandwidth or its pairs at the pair rate,
whichever is larger; the ratio says how far above that floor the code runs.

    python benchmarks/step_profile.py [--sizes 2500 40000] [--rounds 5]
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

from polyshear import box, motion, neighbors, solve  # noqa: E402
from polyshear import forces as forces_module  # noqa: E402
from polyshear.dynamics import Integrator, State  # noqa: E402
from polyshear.solve.gauss_seidel import solve_gauss_seidel  # noqa: E402


@numba.njit(cache=False)
def _triad(a, b, c, reps):
    for _ in range(reps):
        for i in range(a.shape[0]):
            a[i] = b[i] + 1.5 * c[i]


@numba.njit(cache=False, fastmath={"nsz"})
def _pair_rate(dx, dy, s, fx, fy, reps, box_length, shift):
    half = 0.5 * box_length
    inverse = 1.0 / box_length
    for _ in range(reps):
        for q in range(dx.shape[0]):
            x, y = box.minimum_image_wrapped(dx[q], dy[q], box_length, half, inverse, shift)
            d = np.sqrt(x * x + y * y)
            scale = np.maximum(s[q] - d, 0.0) / (d * s[q])
            fx[q] = scale * x
            fy[q] = scale * y


@numba.njit(cache=False)
def _builds(reps, positions, radii, rank, box_length, shift, skin):
    count = 0
    for _ in range(reps):
        row_start, partners = neighbors.build_kernel(positions, radii, rank, box_length, shift, skin)
        first = neighbors.row_of_pairs(row_start)
        count += first.shape[0]
    return count


@numba.njit(cache=False)
def _assemblies(reps, x, y, first, partners, model, shift, scratch, diag, rhs, ci, cj):
    m = 0
    for _ in range(reps):
        _, m = solve.contact_system(x, y, first, partners, model, shift, scratch, diag, rhs, ci, cj)
    return m


@numba.njit(cache=False)
def _solves(reps, ci, cj, diag, rhs, w, warm, space, tol):
    it = 0
    for _ in range(reps):
        w[:, :] = warm
        it += solve_gauss_seidel(ci, cj, diag, rhs, w, space, tol, 20000)
    return it


@numba.njit(cache=False)
def _moves(reps, xy, xy_next, w, dt, rate, box_length, limit2, squares):
    for _ in range(reps):
        motion.move_checked(xy, xy_next, w, dt, rate, box_length, limit2, squares)


@numba.njit(cache=False)
def _bookkeeping(reps, images, squares, scratch, strain_per_step, box_length, step0):
    total = 0.0
    for k in range(reps):
        gamma = (step0 + k) * strain_per_step
        total += box.offset_jit(gamma, box_length) + box.offset_jit(gamma + strain_per_step, box_length)
        crossed = int(np.floor(gamma + strain_per_step) - np.floor(gamma))
        if crossed != 0:
            for i in range(images.shape[0]):
                images[i, 0] += crossed * images[i, 1]
        total += np.sqrt(motion.largest(squares, scratch))
    return total


def cpu_per(call, reps: int, rounds: int) -> float:
    call(1)  # compile
    times = []
    for _ in range(rounds):
        start = time.thread_time()
        call(reps)
        times.append((time.thread_time() - start) / reps)
    return statistics.median(times)


def machine_rates(rounds: int) -> dict:
    big = [np.random.rand(8_000_000) for _ in range(3)]  # 3 x 64 MB
    small = [np.random.rand(16_000) for _ in range(3)]  # 3 x 128 kB: L2
    middle = [np.random.rand(250_000) for _ in range(3)]  # 3 x 2 MB: L3
    stream = 3 * 8 * big[0].size / cpu_per(lambda r: _triad(*big, r), 2, rounds)
    cached = 3 * 8 * small[0].size / cpu_per(lambda r: _triad(*small, r), 2000, rounds)
    l3 = 3 * 8 * middle[0].size / cpu_per(lambda r: _triad(*middle, r), 50, rounds)
    m = forces_module.BLOCK
    rng = np.random.default_rng(0)
    dx, dy, s = rng.random(m) * 3, rng.random(m) * 3, 1.0 + rng.random(m)
    fx, fy = np.empty(m), np.empty(m)
    pair = cpu_per(lambda r: _pair_rate(dx, dy, s, fx, fy, r, 100.0, 3.0), 20000, rounds) / m
    return dict(stream=stream, cached=cached, l3=l3, pair=pair)


def profile(n: int, rounds: int, rates: dict) -> tuple:
    radii, positions, box_length = tiled(tiles_for(n))
    spec = BASE.replace(n=n)
    integ, state = Integrator(spec, radii, box_length), State.at_rest(positions)
    integ.advance(state, 400)  # past the start from rest
    chunk = max(100, int(2e6 / n))
    step_cpu = cpu_per(lambda r: integ.advance(state.copy(), r), chunk, rounds)
    it_step = integ.solver_iterations / chunk
    steps_per_build = chunk / max(integ.rebuilds, 1)  # the builds of the last timed chunk
    shift = box.offset(state.step * spec.strain_per_step, box_length)
    st = integ._stepping
    row_start, partners = neighbors.build_kernel(state.positions, radii, st.rank, box_length, shift, st.skin)
    first = neighbors.row_of_pairs(row_start)
    pairs = len(partners)
    xy = np.ascontiguousarray(state.positions.T)
    scratch = np.empty((5, forces_module.BLOCK))
    space = integ._space
    ci, cj = np.empty(pairs, np.uint32), np.empty(pairs, np.uint32)
    reps = max(3, int(4e6 / n))
    t_build = cpu_per(lambda r: _builds(r, state.positions, radii, st.rank, box_length, shift, st.skin),
                      max(2, reps // 20), rounds)
    t_asm = cpu_per(lambda r: _assemblies(r, xy[0], xy[1], first, partners, integ._model, shift, scratch,
                                          space.diag, space.rhs, ci, cj), reps, rounds)
    m = _assemblies(1, xy[0], xy[1], first, partners, integ._model, shift, scratch, space.diag, space.rhs, ci, cj)
    ci, cj = ci[:m].copy(), cj[:m].copy()
    w, warm = np.empty((n, 2)), state.nonaffine_velocity.copy()
    iterations = _solves(1, ci, cj, space.diag, space.rhs, w, warm, space, spec.solver_tolerance)
    t_solve = cpu_per(lambda r: _solves(r, ci, cj, space.diag, space.rhs, w, warm, space,
                                        spec.solver_tolerance), reps, rounds)
    xy_next, squares = np.empty_like(xy), np.empty(n)
    t_move = cpu_per(lambda r: _moves(r, xy, xy_next, warm, spec.dt_used, spec.strain_rate, box_length, 1e30,
                                      squares), reps, rounds)
    images, bits = state.images.copy(), np.empty(1, np.int64)
    t_le = cpu_per(lambda r: _bookkeeping(r, images, squares, bits, spec.strain_per_step, box_length, state.step),
                   reps, rounds)
    working = 16 * n * 12  # the solve's vectors and the contacts, in bytes
    bw = rates["cached"] if working < 0.75e6 else rates["l3"] if working < 24e6 else rates["stream"]
    cells = (box_length / (2.0 + st.skin)) ** 2
    parts = [
        # name, µs per step, floor in µs per step, what the floor counts
        ("list build (per step)", t_build / steps_per_build,
         max(pairs * 2.5 * rates["pair"], (n * 40 + cells * 8 + pairs * 16) / bw) / steps_per_build,
         f"~2.5 candidate pair tests per listed pair ({pairs} listed), 1 build / {steps_per_build:.0f} steps"),
        ("force + system assembly", t_asm, max(pairs * rates["pair"], (pairs * 8 + n * 56 + m * 8) / bw),
         f"{pairs} listed pairs at the pair rate; list 8 B/pair, disks 56 B, contacts 8 B"),
        (f"solve ({iterations} it here, {it_step:.2f}/step in the run)", t_solve,
         iterations * (2 * m * 40 + n * 16 * 14) / bw + (m * 40 + n * 16 * 6) / bw,
         "per iteration 2 sweeps of 40 B/contact + 14 vector passes of 16 B/disk"),
        ("move + checks", t_move, n * 56 / bw, "56 B per disk"),
        ("Lees–Edwards + rebuild bound", t_le, n * 8 / bw, "8 B per disk (the bound's maximum)"),
    ]
    return [(name, t * 1e6, f * 1e6, note) for name, t, f, note in parts], step_cpu * 1e6, pairs, m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2500, 40000])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    rates = machine_rates(args.rounds)
    print(f"machine: streaming triad {rates['stream'] / 1e9:.1f} GB/s, in-L3 {rates['l3'] / 1e9:.1f} GB/s, "
          f"in-L2 {rates['cached'] / 1e9:.1f} GB/s, "
          f"pair kernel {rates['pair'] * 1e9:.2f} ns/pair (CPU time, one thread, medians of {args.rounds})\n")
    for n in args.sizes:
        parts, step, pairs, m = profile(n, args.rounds, rates)
        print(f"N = {n}: a whole contact step {step:.0f} µs (the step loop), {pairs} listed pairs, {m} contacts\n")
        print("| part | µs per step | floor (µs) | × floor | floor counts |")
        print("|---|---|---|---|---|")
        for name, t, floor, note in parts:
            print(f"| {name} | {t:.1f} | {floor:.1f} | {t / floor:.1f} | {note} |")
        print(f"| sum of parts | {sum(p[1] for p in parts):.1f} | {sum(p[2] for p in parts):.1f} | "
              f"{sum(p[1] for p in parts) / sum(p[2] for p in parts):.1f} | |\n")


if __name__ == "__main__":
    main()
