"""Energy balance of the sheared packing: the power the shear puts in and what is dissipated.

Units as in `polyshear.dynamics` (b = k = 1, lengths <R>, time τ); velocities
v_i = u(y_i) + w_i with u(y) = γ̇ y x̂ and w the nonaffine velocity the step solves for.

For a touching pair with minimum-image separation r_ij = r_i − r_j^img (j's image at
y_j + nL, which moves faster by n γ̇L x̂) the relative velocity, Lees–Edwards jump included, is

    Δv_ij = v_i − v_j^img = γ̇ y_ij x̂ + w_i − w_j .

Exact kinematics of the elastic energy E = Σ_pairs U(r_ij) gives
dE/dt = γ̇ L² σ_el − Σ_i F_i·w_i (σ_el the contact stress `forces.shear_stress`), and the
force balance of each model turns Σ F_i·w_i into dissipation and viscous stress:

- ``mean-field`` (F_i = b w_i): D = b Σ_i |w_i|², no viscous stress;
- ``contact`` (F_i = b Σ_j Δv_ij + b0 w_i):
  D = b Σ_contacts |Δv_ij|² + b0 Σ_i |w_i|², and the viscous pair forces −b Δv_ij carry the
  stress σ_v = (b/L²) Σ_contacts y_ij Δv_ij,x (the yx component: x traction across planes
  of constant y, which the Lees–Edwards boundary works against; these forces are not central).

So dE/dt = P_in − D with P_in = γ̇ L² (σ_el + σ_v). The background drag toward u only
dissipates (its force −b0 w_i has no affine work in the balance). Dropping the jump
(Δv_ij = v_i − v_j with wrapped y) breaks the balance for pairs across the y boundary:
``jump=False`` computes that, for the tests only.

Per-disk dissipation: each contact's b|Δv_ij|² split half to i and half to j, plus the
disk's own drag; the per-disk values sum to D. `polyshear.disk_dissipation` is the
post-pass over a trajectory's frames (why a post-pass, not per-frame storage:
docs/dissipation.md).
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from polyshear import box, solve
from polyshear import forces as forces_module
from polyshear.forces import system_forces_jit
from polyshear.solve.dispatch import NOT_CONVERGED

# whole-system totals of one configuration, per disk (like the potential energy), in k<R>/τ;
# viscous_shear_stress in k/<R>
Power = namedtuple("Power", "input_power viscous_shear_stress dissipation_contact dissipation_drag")


@numba.njit(cache=True, error_model="numpy")
def contact_power(x, y, w, contact_i, contact_j, box_length, shift, rate, drag, jump, disk):
    """Dissipation of the touching pairs (contact_i[p], contact_j[p]) and of the drag.

    ``x``, ``y`` (N,) wrapped positions, ``w`` (N, 2) nonaffine velocities, ``drag`` the
    drag coefficient toward u (b0 in the contact model, b = 1 in mean-field), ``jump``
    whether Δv carries the Lees–Edwards jump (always, except to test that it matters).
    Adds each disk's share to ``disk`` (N,) (zeroed here). Returns (Σ b|Δv_ij|²,
    drag Σ|w_i|², Σ y_ij Δv_ij,x, min over contacts of |Δv_ij|²).
    """
    n = x.shape[0]
    half = 0.5 * box_length
    for i in range(n):
        disk[i] = drag * (w[i, 0] * w[i, 0] + w[i, 1] * w[i, 1])
    drag_total = 0.0
    for i in range(n):
        drag_total += disk[i]
    contact_total = 0.0
    virial = 0.0
    smallest = np.inf
    for p in range(contact_i.shape[0]):
        i = contact_i[p]
        j = contact_j[p]
        _, dy = box.minimum_image_wrapped_scalar(x[i] - x[j], y[i] - y[j], box_length, half, shift)
        ay = dy if jump else y[i] - y[j]
        dvx = rate * ay + w[i, 0] - w[j, 0]
        dvy = w[i, 1] - w[j, 1]
        d = dvx * dvx + dvy * dvy
        contact_total += d
        smallest = min(smallest, d)
        disk[i] += 0.5 * d
        disk[j] += 0.5 * d
        virial += dy * dvx
    return contact_total, drag_total, virial, smallest


@numba.njit(cache=True)
def observe_kernel(positions, warm, shift, model, stepping, pairs, settings, space, w, disk, jump):
    """Energy, virial, w and the `contact_power` sums at these positions, for
    `polyshear.dynamics.Integrator.observe` (its model, stepping, pair list (row_start,
    partners, first, buffers) holding every contact, settings and workspace): w as the step
    computes it, warm-started from ``warm``. Returns (status, energy, Σ x_ij F_ij,y, Σ b|Δv|²,
    drag Σ|w|², Σ y_ij Δv_ij,x, min |Δv|², pairs overlapping by more than half σ, CG
    iterations); per-disk dissipation into ``disk``. w, the overlap count and the
    iterations are those of the next step, which may take them (`polyshear.step_loop`)."""
    radii = model.radii
    box_length = model.box_length
    row_start, partners, first, buffers = pairs
    xy = np.empty((2, positions.shape[0]))
    xy[0] = positions[:, 0]
    xy[1] = positions[:, 1]
    scratch = np.empty((7, forces_module.BLOCK))
    m = 0
    if stepping.contact_model:  # as solve.contact_velocities, keeping the contact count
        forces = np.empty_like(positions)
        _, energy, virial_xy, _ = system_forces_jit(positions, radii, box_length, shift, row_start, partners,
                                                    model.law, forces)
        deep, m = solve.contact_system(xy[0], xy[1], first, partners, model, shift, scratch, space.diag, space.rhs,
                                       buffers.contact_i, buffers.contact_j)
        for i in range(w.shape[0]):
            w[i, 0] = warm[i, 0] if settings.warm_start else 0.0
            w[i, 1] = warm[i, 1] if settings.warm_start else 0.0
        it = solve.solve_contacts(xy, box_length, shift, buffers, m, w, settings, space)
        if it < 0:
            return NOT_CONVERGED, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0
        drag = model.b0
    else:  # b = 1: w = F, all of it drag toward u; the energy and virial from the same pass
        deep, energy, virial_xy = forces_module.list_forces_observed(xy[0], xy[1], radii, box_length, shift, first,
                                                                     partners, model.law, w, scratch)
        it = 0
        drag = 1.0
    contact, drag_total, viscous, smallest = contact_power(
        xy[0], xy[1], w, buffers.contact_i[:m], buffers.contact_j[:m], box_length, shift, model.rate, drag, jump, disk)
    return 0, energy, virial_xy, contact, drag_total, viscous, smallest, deep, it


def power(shear_stress, contact_total, drag_total, virial, n, box_length, rate) -> Power:
    """`Power` per disk from the whole-system sums of `contact_power` and σ_el."""
    area = box_length * box_length
    viscous = virial / area
    return Power(rate * area * (shear_stress + viscous) / n, viscous, contact_total / n, drag_total / n)
