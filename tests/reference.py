"""Slow, obviously-right NumPy references (O(N²)) shared by the tests and the benchmarks.

Every pair is taken at its nearest Lees–Edwards image found by trying all nine image
vectors explicitly (no rounding tricks), so these share no code with the kernels.
"""

from __future__ import annotations

import numpy as np


def nearest_images(positions, box_length, shift):
    """(N, N, 2) separations r_i - r_j at the nearest of the 9 neighbouring images."""
    p = np.asarray(positions, dtype=float)
    raw = p[:, None, :] - p[None, :, :]
    best = None
    for ny in (-1, 0, 1):
        for nx in (-1, 0, 1):
            # image of j displaced by (nx L + ny s, ny L)
            cand = raw - np.array([nx * box_length + ny * shift, ny * box_length])
            # the x offset may need one more box length when ny·s is large
            for extra in (-1, 0, 1):
                c = cand - np.array([extra * box_length, 0.0])
                if best is None:
                    best = c.copy()
                else:
                    closer = np.sum(c**2, axis=-1) < np.sum(best**2, axis=-1)
                    best[closer] = c[closer]
    return best


def pairs_within(positions, radii, box_length, shift, skin):
    """Set of pairs (i < j) with nearest-image distance below R_i + R_j + skin."""
    sep = nearest_images(positions, box_length, shift)
    d = np.sqrt(np.sum(sep**2, axis=-1))
    cut = radii[:, None] + radii[None, :] + skin
    i, j = np.nonzero(np.triu(d < cut, k=1))
    return set(zip(i.tolist(), j.tolist()))


def forces_energy_stress(positions, radii, box_length, shift, contact_law="durian"):
    """Forces (N, 2), energy per particle and σ_xy = -(1/L²) Σ_{i<j} x_ij F_ij,y."""
    sep = nearest_images(positions, box_length, shift)
    d = np.sqrt(np.sum(sep**2, axis=-1))
    sigma = radii[:, None] + radii[None, :]
    n = len(radii)
    touching = (d < sigma) & ~np.eye(n, dtype=bool)
    overlap = np.where(touching, sigma - d, 0.0)
    magnitude = overlap / sigma if contact_law == "durian" else overlap
    pair_energy = 0.5 * overlap * magnitude
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(touching[..., None], sep / d[..., None], 0.0)
    pair_force = magnitude[..., None] * unit  # force on i from j
    forces = pair_force.sum(axis=1)
    energy = 0.5 * pair_energy.sum() / n
    stress = -0.5 * np.sum(sep[..., 0] * pair_force[..., 1]) / box_length**2
    return forces, energy, stress


def contact_system(positions, radii, box_length, shift, strain_rate, background_drag, contact_law="durian"):
    """Dense matrix A (N, N) and right-hand side (N, 2) of the contact model, written in v.

    Force balance F_i + Σ_j (v_j^img - v_i) + b0 (u(y_i) - v_i) = 0 with b = 1, where
    v_j^img = v_j + n γ̇ L x̂ is the velocity of the image of j touching i (n its image
    row relative to j: the image at y_j + n L moves faster by n γ̇ L). Also returns the
    affine velocities u (N, 2).
    """
    n = len(radii)
    forces, _, _ = forces_energy_stress(positions, radii, box_length, shift, contact_law)
    sep = nearest_images(positions, box_length, shift)
    d = np.sqrt(np.sum(sep**2, axis=-1))
    touching = (d < radii[:, None] + radii[None, :]) & ~np.eye(n, dtype=bool)
    y = np.asarray(positions)[:, 1]
    # image row of the j touching i: y_j + n L = y_i - sep_y
    rows = np.rint((y[:, None] - sep[..., 1] - y[None, :]) / box_length)
    a = background_drag * np.eye(n) + np.diag(touching.sum(axis=1)) - touching.astype(float)
    rhs = forces.copy()
    rhs[:, 0] += background_drag * strain_rate * y
    rhs[:, 0] += np.sum(np.where(touching, rows * strain_rate * box_length, 0.0), axis=1)
    affine = np.zeros((n, 2))
    affine[:, 0] = strain_rate * y
    return a, rhs, affine


def contact_velocities(positions, radii, box_length, shift, strain_rate, background_drag, contact_law="durian"):
    """Velocities v (N, 2) of the contact model by a dense direct solve (numpy.linalg.solve)."""
    a, rhs, _ = contact_system(positions, radii, box_length, shift, strain_rate, background_drag, contact_law)
    return np.linalg.solve(a, rhs)


_PACKINGS: dict = {}


def packing(**spec_changes):
    """A relaxed packing (radii, positions, L) for SimulationSpec(**spec_changes), cached per session."""
    from polyshear import packing as packing_module
    from polyshear.spec import SimulationSpec

    key = tuple(sorted(spec_changes.items()))
    if key not in _PACKINGS:
        _PACKINGS[key] = packing_module.jammed_packing(SimulationSpec(**spec_changes))
    radii, positions, box_length = _PACKINGS[key]
    return radii.copy(), positions.copy(), box_length
