"""Contact laws: the pair formula, then the whole system over a half pair list.

Two disks i, j overlap when d_ij < σ_ij = R_i + R_j; with r_ij = r_i - r_j (minimum
image) the force on i is along r_ij with magnitude

- ``durian``   (law code 0): k·(σ_ij - d_ij)/σ_ij, i.e. F_ij = k [1/d_ij - 1/σ_ij] r_ij,
  pair energy k (σ - d)² / (2 σ);
- ``harmonic`` (law code 1): k·(σ_ij - d_ij), pair energy k (σ - d)² / 2.

Units: k = 1, lengths in <R>.

Shear stress sign and normalisation: ``shear_stress`` is the contact part of the
Cauchy shear stress σ_xy = -(1/L²) Σ_{i<j} x_ij F_ij,y (tension positive; in units of
k/<R> for the durian law). Under u = γ̇ y x̂ contacts along the compressive direction
(x_ij y_ij < 0) carry the larger forces, so σ_xy > 0 in steady shear.

Arrays: positions (N, 2) float64 wrapped into [0, L)², radii (N,), forces (N, 2)
(written, not accumulated). Pair lists are the CSR half lists of `polyshear.neighbors`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from polyshear import box, neighbors
from polyshear.errors import InputError

LAWS = {"durian": 0, "harmonic": 1}


def law_code(contact_law: str) -> int:
    if contact_law not in LAWS:
        raise InputError(f"unknown contact_law {contact_law!r} (choose from {', '.join(LAWS)})")
    return LAWS[contact_law]


@numba.njit(cache=True, inline="always")
def pair_magnitude(overlap, sigma, law):
    """Repulsive force magnitude of a pair with this overlap (> 0) and contact distance σ."""
    if law == 0:
        return overlap / sigma
    return overlap


@numba.njit(cache=True, inline="always")
def pair_energy(overlap, sigma, law):
    if law == 0:
        return 0.5 * overlap * overlap / sigma
    return 0.5 * overlap * overlap


@numba.njit(cache=True, error_model="numpy")
def system_forces_jit(positions, radii, box_length, shift, row_start, partners, law, forces):
    """Contact forces of the whole system into ``forces``; returns (n_contacts, energy,
    Σ x_ij F_ij,y, max overlap/σ).

    The plain one-pass form over the CSR half list, with energy and virial: used for
    observables and relaxation (`system_forces` is its Python front end).
    """
    n = positions.shape[0]
    half = 0.5 * box_length
    for i in range(n):
        forces[i, 0] = 0.0
        forces[i, 1] = 0.0
    n_contacts = 0
    energy = 0.0
    virial_xy = 0.0
    worst = 0.0
    for i in range(n):
        xi = positions[i, 0]
        yi = positions[i, 1]
        ri = radii[i]
        fxi = 0.0
        fyi = 0.0
        for p in range(row_start[i], row_start[i + 1]):
            j = partners[p]
            dx, dy = box.minimum_image_wrapped_scalar(xi - positions[j, 0], yi - positions[j, 1], box_length, half,
                                                      shift)
            sigma = ri + radii[j]
            d2 = dx * dx + dy * dy
            if d2 >= sigma * sigma:
                continue
            d = math.sqrt(d2)
            overlap = sigma - d
            scale = pair_magnitude(overlap, sigma, law) / d
            fx = scale * dx
            fy = scale * dy
            fxi += fx
            fyi += fy
            forces[j, 0] -= fx
            forces[j, 1] -= fy
            energy += pair_energy(overlap, sigma, law)
            virial_xy += dx * fy
            if overlap > worst * sigma:
                worst = overlap / sigma
            n_contacts += 1
        forces[i, 0] += fxi
        forces[i, 1] += fyi
    return n_contacts, energy, virial_xy, worst


# The step loop's form: the half list is walked in blocks of BLOCK pairs. For each block
# the raw separations and σ are gathered into small contiguous buffers (they stay in L1),
# the pair forces are computed in a flat loop the compiler vectorises (SIMD sqrt and
# division), and the forces are added to i and subtracted from j in pair order. A pair
# that does not touch contributes exact zeros, so the sums do not depend on which
# non-touching pairs the list holds (the bits of a step do not depend on when the list
# was rebuilt), and memory traffic per step is the list itself: O(N) with no cache cliff.
BLOCK = 512
# only "no signed zeros": no reassociation, contraction (FMA) or approximate reciprocals,
# so the SIMD code gives the same bits as scalar code on any x86-64 CPU (a trajectory
# resumed on another machine continues identically)
_FAST = {"nsz"}


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _pair_force(x, y, s, box_length, half, inverse, shift, durian):
    """One gathered pair: its minimum-image separation, d², d, overlap and force scale."""
    x, y = box.minimum_image_wrapped(x, y, box_length, half, inverse, shift)
    d2 = x * x + y * y
    d = np.sqrt(d2)
    overlap = np.maximum(s - d, 0.0)
    # magnitude overlap / σ (durian) or overlap (harmonic), along r_ij / d
    scale = overlap / (d * (durian * s + 1.0 - durian))
    return x, y, d2, d, overlap, scale


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _block_terms(dx, dy, sigma, m, box_length, shift, durian, fx, fy):
    half = 0.5 * box_length
    inverse = 1.0 / box_length
    deep = 0
    for q in range(m):
        s = sigma[q]
        x, y, _, _, overlap, scale = _pair_force(dx[q], dy[q], s, box_length, half, inverse, shift, durian)
        fx[q] = scale * x
        fy[q] = scale * y
        dy[q] = y
        sigma[q] = 1.0 if overlap > 0.0 else 0.0
        deep += overlap > 0.5 * s
    return deep


@numba.njit(cache=True, inline="always")
def gather_block(x, y, radii, first, partners, p0, m, dx, dy, sigma):
    """Raw separations x_i - x_j, y_i - y_j and σ_ij of pairs p0 .. p0 + m into the buffers."""
    for q in range(m):
        i = first[p0 + q]
        j = partners[p0 + q]
        dx[q] = x[i] - x[j]
        dy[q] = y[i] - y[j]
        sigma[q] = radii[i] + radii[j]


@numba.njit(cache=True, inline="always")
def block_terms(dx, dy, sigma, m, box_length, shift, law, fx, fy):
    """Pair forces of a gathered block into fx, fy; dy becomes the minimum-image y_i - y_j
    and sigma the touching flag (1.0 / 0.0). Returns the number of pairs overlapping by
    more than half their contact distance."""
    return _block_terms(dx, dy, sigma, m, box_length, shift, 1.0 if law == 0 else 0.0, fx, fy)


@numba.njit(cache=True, error_model="numpy")
def list_forces(x, y, radii, box_length, shift, first, partners, law, forces, scratch):
    """Contact forces into ``forces`` (N, 2) from the pairs (first[p], partners[p]).

    ``x``, ``y`` (N,) are the coordinates as separate arrays (faster gathers).
    ``scratch`` is (5, BLOCK). Returns the number of pairs overlapping by more than half
    their contact distance.
    """
    # (F_x, F_y) as one complex number: the scatter moves both in one 16-byte access
    # (componentwise sums, the same bits; 1.19x faster scatter at N = 2500)
    pair_force = forces.reshape(forces.size).view(np.complex128)
    pair_force[:] = 0.0
    dx = scratch[0]
    dy = scratch[1]
    sigma = scratch[2]
    fx = scratch[3]
    fy = scratch[4]
    block = scratch.shape[1]
    count = partners.shape[0]
    deep = 0
    for p0 in range(0, count, block):
        m = min(block, count - p0)
        gather_block(x, y, radii, first, partners, p0, m, dx, dy, sigma)
        deep += block_terms(dx, dy, sigma, m, box_length, shift, law, fx, fy)
        for q in range(m):
            f = complex(fx[q], fy[q])
            pair_force[first[p0 + q]] += f
            pair_force[partners[p0 + q]] -= f
    return deep


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST, inline="always")
def _block_terms_observed(dx, dy, sigma, m, box_length, shift, durian, fx, fy, e, v):
    """`_block_terms`' fx, fy and, per pair, the energy and x_ij F_ij,y terms as
    `system_forces_jit` forms them (zeros unless d² < σ², its test)."""
    half = 0.5 * box_length
    inverse = 1.0 / box_length
    deep = 0
    for q in range(m):
        s = sigma[q]
        x, y, d2, d, overlap, scale = _pair_force(dx[q], dy[q], s, box_length, half, inverse, shift, durian)
        fx[q] = scale * x
        fy[q] = scale * y
        law_scale = s if durian > 0.5 else 1.0  # σ exactly (durian * s + 1 - durian rounds)
        counted = np.float64(d2 < s * s)  # a multiply, not a branch: the loop stays SIMD (x 1.0 is exact)
        e[q] = 0.5 * overlap * overlap / law_scale * counted
        v[q] = x * ((overlap / law_scale) / d * y) * counted
        deep += overlap > 0.5 * s
    return deep


@numba.njit(cache=True, error_model="numpy")
def list_forces_observed(x, y, radii, box_length, shift, first, partners, law, forces, scratch):
    """`list_forces` (the same bits) with the energy and Σ x_ij F_ij,y of `system_forces_jit`
    (the same bits: its terms, summed in its pair order) from the same pass: what a
    mean-field observation needs (`polyshear.dissipation.observe_kernel`). ``scratch`` is
    (7, BLOCK). Returns (deep pairs, energy, virial)."""
    pair_force = forces.reshape(forces.size).view(np.complex128)
    pair_force[:] = 0.0
    dx, dy, sigma, fx, fy, e, v = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5], scratch[6]
    block = scratch.shape[1]
    count = partners.shape[0]
    deep = 0
    energy = 0.0
    virial_xy = 0.0
    durian = 1.0 if law == 0 else 0.0
    for p0 in range(0, count, block):
        m = min(block, count - p0)
        gather_block(x, y, radii, first, partners, p0, m, dx, dy, sigma)
        deep += _block_terms_observed(dx, dy, sigma, m, box_length, shift, durian, fx, fy, e, v)
        for q in range(m):
            f = complex(fx[q], fy[q])
            pair_force[first[p0 + q]] += f
            pair_force[partners[p0 + q]] -= f
            energy += e[q]
            virial_xy += v[q]
    return deep, energy, virial_xy


def system_forces(positions, radii, box_length, shift, contact_law="durian", pairs=None):
    """Forces (N, 2), energy per particle and shear stress σ_xy of a configuration.

    ``pairs`` is a `neighbors.build` result (built here with the default skin if None).
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    if pairs is None:
        pairs = neighbors.build(positions, radii, box_length, shift)
    forces = np.empty_like(positions)
    _, energy, virial_xy, _ = system_forces_jit(
        positions, radii, float(box_length), float(shift), pairs[0], pairs[1], law_code(contact_law), forces
    )
    n = len(radii)
    return forces, energy / n, -virial_xy / box_length**2

