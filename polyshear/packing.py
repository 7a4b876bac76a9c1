"""The initial jammed state: random placement relaxed to mechanical equilibrium at φ.

Method: radii from `polyshear.sizes.sample` with ``np.random.default_rng(spec.seed)``
(so their mean is exactly 1), the box side from ``spec.box_length(radii)``, positions
uniform in [0, L)² from the same generator; then the elastic energy (``spec.contact_law``,
no shear, periodic box) is minimised with FIRE (Bitzek et al., PRL 97, 170201 (2006);
unit masses, semi-implicit Euler, standard parameters N_min = 5, f_inc = 1.1,
f_dec = 0.5, α₀ = 0.1, f_α = 0.99, Δt₀ = 0.05, Δt_max = 0.5, at most
``MAX_MOVE`` per iteration).

Stopping rule: max_i |F_i| < ``FORCE_TOLERANCE`` (units of k; rattlers have F = 0),
i.e. every disk is in force balance to far better than the forces the shear later
exerts (~ b γ̇ <R> = 1e-4). If that is not reached within ``MAX_ITERATIONS`` an
`InputError` is raised.

The returned particles are ordered spatially (strips of height ``STRIP`` along y, by x
within a strip): shear moves disks along x, so neighbours stay close in memory for the
whole run. Deterministic: the same spec gives the same bits.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from polyshear import box, neighbors, sizes
from polyshear.errors import InputError
from polyshear.forces import law_code, system_forces_jit

FORCE_TOLERANCE = 1e-9
MAX_ITERATIONS = 1_000_000
MAX_MOVE = 0.1
STRIP = 4.0


def random_placement(spec):
    """Seeded radii (N,), uniform positions (N, 2) and box side L (before relaxation)."""
    rng = np.random.default_rng(spec.seed)
    radii = sizes.sample(spec.n, spec.distribution, spec.alpha, rng)
    box_length = spec.box_length(radii)
    positions = rng.random((spec.n, 2)) * box_length
    return radii, positions, box_length


def jammed_packing(spec):
    """``(radii (N,), positions (N, 2), box_length)``: a relaxed packing at ``spec.phi``."""
    radii, positions, box_length = random_placement(spec)
    neighbors.check_box(radii, box_length, neighbors.DEFAULT_SKIN)
    iterations = relax(positions, radii, box_length, spec.contact_law)
    if iterations < 0:
        raise InputError(
            f"the packing at phi={spec.phi} did not relax to max|F| < {FORCE_TOLERANCE:g}"
            f" within {MAX_ITERATIONS} FIRE iterations"
        )
    order = np.lexsort((positions[:, 0], np.floor(positions[:, 1] / STRIP)))
    return radii[order].copy(), positions[order].copy(), box_length


def relax(positions, radii, box_length, contact_law="durian", force_tolerance=FORCE_TOLERANCE,
          max_iterations=MAX_ITERATIONS):
    """FIRE energy minimisation of ``positions`` in place (no shear); returns iterations or -1."""
    return _fire(positions, radii, neighbors.size_rank(radii), float(box_length), law_code(contact_law),
                 neighbors.DEFAULT_SKIN, float(force_tolerance), int(max_iterations))


@numba.njit(cache=True)
def _fire(positions, radii, rank, box_length, law, skin, force_tolerance, max_iterations):
    n = positions.shape[0]
    images = np.zeros((n, 2), dtype=np.int64)
    forces = np.zeros((n, 2))
    velocity = np.zeros((n, 2))
    moved = np.zeros((n, 2))  # displacement since the last list build
    dt, dt_max, alpha = 0.05, 0.5, 0.1
    n_positive = 0
    row_start, partners = neighbors.build_kernel(positions, radii, rank, box_length, 0.0, skin)
    max_moved = 0.0
    for it in range(max_iterations):
        if 2.0 * max_moved >= skin:
            row_start, partners = neighbors.build_kernel(positions, radii, rank, box_length, 0.0, skin)
            moved[:, :] = 0.0
            max_moved = 0.0
        system_forces_jit(positions, radii, box_length, 0.0, row_start, partners, law, forces)
        power = 0.0
        f2_max = 0.0
        v2 = 0.0
        f2 = 0.0
        for i in range(n):
            fi2 = forces[i, 0] ** 2 + forces[i, 1] ** 2
            f2_max = max(f2_max, fi2)
            f2 += fi2
            v2 += velocity[i, 0] ** 2 + velocity[i, 1] ** 2
            power += forces[i, 0] * velocity[i, 0] + forces[i, 1] * velocity[i, 1]
        if f2_max < force_tolerance * force_tolerance:
            return it
        if power > 0.0:
            mix = alpha * math.sqrt(v2 / f2)
            for i in range(n):
                velocity[i, 0] = (1.0 - alpha) * velocity[i, 0] + mix * forces[i, 0]
                velocity[i, 1] = (1.0 - alpha) * velocity[i, 1] + mix * forces[i, 1]
            if n_positive > 5:
                dt = min(dt * 1.1, dt_max)
                alpha *= 0.99
            n_positive += 1
        else:
            velocity[:, :] = 0.0
            dt *= 0.5
            alpha = 0.1
            n_positive = 0
        largest2 = 0.0
        for i in range(n):
            velocity[i, 0] += dt * forces[i, 0]
            velocity[i, 1] += dt * forces[i, 1]
            largest2 = max(largest2, velocity[i, 0] ** 2 + velocity[i, 1] ** 2)
        scale = dt
        if largest2 * dt * dt > MAX_MOVE * MAX_MOVE:
            scale = MAX_MOVE / math.sqrt(largest2)
        for i in range(n):
            dx = scale * velocity[i, 0]
            dy = scale * velocity[i, 1]
            positions[i, 0] += dx
            positions[i, 1] += dy
            moved[i, 0] += dx
            moved[i, 1] += dy
            max_moved = max(max_moved, math.sqrt(moved[i, 0] ** 2 + moved[i, 1] ** 2))
        box.wrap(positions, images, box_length, 0.0)
    return -1
