"""The contact and mean-field step loop of `polyshear.dynamics` as Numba kernels: the whole
loop of `Integrator.advance` (`advance_kernel`) and one step's w from a given pair list
(`velocities_once`). What they compute, the rebuild rule and the failure statuses:
`polyshear.dynamics`'s module docstring; the arrays as there.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from polyshear import box, dissipation, motion, neighbors, solve
from polyshear import forces as forces_module
from polyshear.solve.dispatch import DEEP_OVERLAP

MAX_STEP_DISPLACEMENT = 0.25  # <R> per step: far beyond quasi-static motion (~γ̇ dt <R>)


@numba.njit(cache=True)
def velocities_once(positions, warm, shift, model, stepping, pairs, settings, space, w):
    """w (N, 2) of one step from these positions and ``pairs`` (`Integrator._pairs_at`);
    returns (status, iterations)."""
    _, partners, first, buffers = pairs
    xy = np.empty((2, positions.shape[0]))
    xy[0] = positions[:, 0]
    xy[1] = positions[:, 1]
    scratch = np.empty((5, forces_module.BLOCK))
    if not stepping.contact_model:  # b = 1: w = F
        forces_module.list_forces(xy[0], xy[1], model.radii, model.box_length, shift, first, partners, model.law, w,
                                  scratch)
        return 0, 0
    return solve.contact_velocities(xy, shift, first, partners, model, buffers, scratch, w, warm, False, settings,
                                    space)


@numba.njit(cache=True, inline="always")
def _list_outgrown(step, build_step, strain_per_step, r_max, max_drift, skin):
    """Whether affine + nonaffine motion since the build could reach the skin (or no list yet)."""
    sheared = (step - build_step) * strain_per_step
    return build_step < 0 or sheared * (2.0 * r_max + 2.0 * max_drift) + 2.0 * max_drift >= skin


@numba.njit(cache=True, inline="always")
def _rebuilt(positions, radii, rank, box_length, shift, skin, buffers):
    """A fresh pair list at these positions, its row table, and buffers large enough for it."""
    row_start, partners = neighbors.build_kernel(positions, radii, rank, box_length, shift, skin)
    first = neighbors.row_of_pairs(row_start)
    if partners.shape[0] > buffers.contact_i.shape[0]:
        buffers = solve.pair_buffers(partners.shape[0] + partners.shape[0] // 8)
    return row_start, partners, first, buffers


@numba.njit(cache=True, nogil=True, error_model="numpy")  # nogil: a run's commits overlap its steps
def advance_kernel(positions, images, velocities, step0, n_steps, model, stepping, settings, space, spare, pairs,
                    build_step, max_drift, observe, observed_w, disk, primed, primed_iterations):
    """The whole step loop. Returns (status, steps done, CG iterations, list builds, pairs,
    build step, drift, observed): the list and its bound's state as the loop leaves them,
    and if ``observe`` (and the steps succeeded) `dissipation.observe_kernel`'s sums at the
    state reached (w into ``observed_w`` (N, 2), per-disk dissipation into ``disk`` (N,)),
    else zeros. ``primed``: ``observed_w`` holds the first step's w already (the last
    call's observation of this very state, settings and warm start, with
    ``primed_iterations`` CG iterations and no deep overlap), which the step then takes
    instead of computing it again (the same bits).

    ``model`` a `solve.Model`, ``stepping`` a `Stepping`, ``settings`` and ``space`` the
    solve's (`polyshear.solve.workspace`), ``spare`` (N, 2) the second velocity buffer.
    ``pairs`` (row_start, partners, first, `solve.PairBuffers`) is a list valid at step0
    built at ``build_step`` with the bound's ``max_drift`` since (``build_step`` < 0: none,
    built at the first step); it is kept only while the rebuild bound allows.
    Inside the loop the positions live in ``xy`` (x and y rows, what the force gathers
    read); ``positions`` is written back once, at the end or before a failure return.
    """
    radii = model.radii
    rank = stepping.rank
    box_length = model.box_length
    strain_per_step = stepping.strain_per_step
    dt = stepping.dt
    rate = model.rate
    skin = stepping.skin
    r_max = stepping.r_max
    n = positions.shape[0]
    max_step2 = MAX_STEP_DISPLACEMENT * MAX_STEP_DISPLACEMENT
    builds = 0
    iterations = 0
    # max_drift bounds the nonaffine displacement of any disk since the build: Σ_steps dt max_i |w_i|
    # (no per-disk bookkeeping: as few rebuilds as the exact per-disk maximum, docs/performance.md)
    row_start, partners, first, buffers = pairs
    scratch = np.empty((5, forces_module.BLOCK))
    xy = np.empty((2, n))
    xy[0] = positions[:, 0]
    xy[1] = positions[:, 1]
    xy_next = np.empty((2, n))
    squares = np.empty(n)  # |w_i|² of the step, for the rebuild bound
    largest_bits = np.empty(1, dtype=np.int64)
    # double buffers, swapped after each good step (no copies): the positions, and the
    # velocities (w of the last good step, the warm start) with spare
    last = velocities
    status = 0
    done = n_steps
    for k in range(n_steps):
        step = step0 + k
        gamma = step * strain_per_step
        shift = box.offset_jit(gamma, box_length)
        if _list_outgrown(step, build_step, strain_per_step, r_max, max_drift, skin):
            if k > 0:
                motion.store_rows(xy, positions)
            row_start, partners, first, buffers = _rebuilt(positions, radii, rank, box_length, shift, skin, buffers)
            build_step = step
            builds += 1
            max_drift = 0.0
        if k == 0 and primed:
            spare[:, :] = observed_w
            it = primed_iterations
            status = 0
        elif stepping.contact_model:
            status, it = solve.contact_velocities(xy, shift, first, partners, model, buffers, scratch, spare, last,
                                                  True, settings, space)
        else:  # b = 1: w = F
            it = 0
            deep = forces_module.list_forces(xy[0], xy[1], radii, box_length, shift, first, partners, model.law,
                                             spare, scratch)
            status = DEEP_OVERLAP if deep > 0 else 0
        if status:
            done = k
            break
        iterations += it
        # the whole step is checked before it is taken: xy stays as it was on failure
        outside, status = motion.move_checked(xy, xy_next, spare, dt, rate, box_length, max_step2 / (dt * dt), squares)
        if status:
            done = k
            break
        xy, xy_next = xy_next, xy
        last, spare = spare, last
        new_gamma = (step + 1) * strain_per_step
        crossed = int(math.floor(new_gamma) - math.floor(gamma))  # box.advance_strain: n_x += n_y
        if crossed != 0:
            for i in range(n):
                images[i, 0] += crossed * images[i, 1]
        new_shift = box.offset_jit(new_gamma, box_length)
        if outside:
            for i in range(n):  # rare: only then the image counts are touched
                x = xy[0, i]
                y = xy[1, i]
                if not (0.0 <= x < box_length and 0.0 <= y < box_length):
                    x, y, images[i, 0], images[i, 1] = box.wrap_one(x, y, images[i, 0], images[i, 1], box_length,
                                                                    new_shift)
                    xy[0, i] = x
                    xy[1, i] = y
        max_drift += dt * math.sqrt(motion.largest(squares, largest_bits))
    motion.store_rows(xy, positions)
    velocities[:, :] = last  # w of the last good step, whichever buffer holds it (a no-op if the state's)
    seen = (0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0)
    if observe and status == 0:
        step = step0 + done
        shift = box.offset_jit(step * strain_per_step, box_length)
        if _list_outgrown(step, build_step, strain_per_step, r_max, max_drift, skin):  # as the next step would
            row_start, partners, first, buffers = _rebuilt(positions, radii, rank, box_length, shift, skin, buffers)
            build_step = step
            builds += 1
            max_drift = 0.0
        seen = dissipation.observe_kernel(positions, velocities, shift, model, stepping,
                                          (row_start, partners, first, buffers), settings, space, observed_w, disk,
                                          True)
    return status, done, iterations, builds, (row_start, partners, first, buffers), build_step, max_drift, seen
