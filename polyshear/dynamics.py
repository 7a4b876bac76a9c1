"""Overdamped Durian dynamics under Lees–Edwards shear: the state and its integrator.

Imposed flow u(y) = γ̇ y x̂ (box.py conventions); each disk moves with v_i = u(y_i) + w_i
and the integrator solves for the nonaffine velocity w_i (units: lengths <R>, k = b = 1,
time τ = b<R>/k). Explicit (forward Euler) steps of ``spec.dt_used``:

- ``mean-field``: b (v_i - u(y_i)) = F_i, so w_i = F_i / b.
- ``contact`` (the paper's): every overlapping pair adds a drag b (v_j - v_i), and a
  background drag b0 (u(y_i) - v_i) with b0 = spec.background_drag·b keeps disks
  without contacts defined. Force balance on every disk, written for w, is the sparse
  symmetric positive-definite system
      (b0 + b z_i) w_i - b Σ_j w_j = F_i + b γ̇ Σ_j Δy_ji x̂ ,
  z_i the number of contacts of i and Δy_ji = y_j - y_i the minimum-image separation,
  which carries the velocity jump γ̇L of images across the y boundary. It is solved by
  conjugate gradients under the ``spec.preconditioner``: symmetric Gauss–Seidel (the
  default), two-level or Jacobi (`polyshear.solve`, which also assembles it),
  warm-started from the previous step's w (``State.nonaffine_velocity``), to relative residual
  ``spec.solver_tolerance`` (‖r‖ <= tol·‖rhs‖). Only touching pairs enter, in list order;
  the system is assembled in the same pass over the list as the forces.

Why the solve, tolerance, preconditioner, warm start, time step and background drag are
what they are, with the measurements: docs/performance.md.

Step n (strain γ_n = n·spec.strain_per_step, offset s_n): forces at (positions, s_n),
then r_i += dt (u(y_i) + w_i), then the strain becomes γ_{n+1} (n_x += n_y when it
crosses an integer, see `box.advance_strain`) and positions are wrapped with s_{n+1}.

Neighbours: a half Verlet list (`polyshear.neighbors`) rebuilt at the start of an
``advance`` call on a state other than the one the last call left, and whenever the
rebuild bound (affine + nonaffine motion since the build, the nonaffine part bounded by
Σ_steps dt max_i |w_i|) reaches the skin. Forces and the solve only use the overlapping
pairs, summed in the list's sorted order, so the bits do not depend on when the list was
built: ``advance(s, a); advance(s, b)`` equals ``advance(s, a + b)`` bit for bit.

Failure: on non-finite velocities, a step that moves a disk more than
``MAX_STEP_DISPLACEMENT``, an overlap beyond ``MAX_OVERLAP``·σ_ij or a solve that does
not converge, `advance` stops *before* that step (the state stays finite, at the last
good step) and raises `UnstableError` naming dt.

Observables (`Integrator.observe`, what each sample of a run records): energy, contact
stress and the energy balance of `polyshear.dissipation`, from a list holding every contact
and the w the next step takes (the same solve, warm start and bits), so recording leaves the
trajectory alone; ``advance(..., observe=True)`` computes them in the same kernel call, and
the next step from that state then takes that w instead of solving again.

The step loop itself (Numba) is `polyshear.step_loop`; the pair list and its bound are kept
between calls on the same state (`Integrator._kept_for`), which changes no bit (above).

Arrays: positions (N, 2) float64 in [0, L)², images (N, 2) int64, nonaffine_velocity
(N, 2) float64 (w of the last step; ``velocities`` is its old name).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from polyshear import box, dissipation, neighbors, solve
from polyshear import forces as forces_module
from polyshear.errors import InputError
from polyshear.forces import law_code, system_forces_jit
from polyshear.solve.dispatch import DEEP_OVERLAP, NOT_CONVERGED
from polyshear.spec import SimulationSpec
from polyshear.step_loop import MAX_STEP_DISPLACEMENT
from polyshear.step_loop import advance_kernel as _advance_kernel
from polyshear.step_loop import velocities_once as _velocities_once

MAX_OVERLAP = 0.5  # overlap / σ_ij: no stable packing at φ < 1 comes close
MAX_SOLVER_ITERATIONS = 20000

_REASONS = {
    1: "non-finite velocities",
    2: "a disk moved more than {:g} <R> in one step".format(MAX_STEP_DISPLACEMENT),
    DEEP_OVERLAP: "overlaps above {:g} of the contact distance".format(MAX_OVERLAP),
    NOT_CONVERGED: "the contact velocity solve did not converge",
}

# what the step loop needs besides the solve's `solve.Model`: the radius rank order of the
# neighbour list, its skin, the largest radius, the strain and time per step, the model
Stepping = namedtuple("Stepping", "rank skin r_max strain_per_step dt contact_model")
# what a sample records: energy per disk, contact shear stress, and the `dissipation.Power` fields
Observables = namedtuple("Observables", ("potential_energy", "shear_stress") + dissipation.Power._fields)
# the pair list kept between calls: ``pairs`` (row_start, partners, first, `solve.PairBuffers`),
# the step it was built at, the bound's Σ dt max|w| since, and the state it is valid for
_Kept = namedtuple("_Kept", "pairs build_step drift step positions")


class UnstableError(InputError):
    """The explicit integration diverged: the step dt is too large."""


@dataclass
class State:
    positions: np.ndarray  # (N, 2) float64, wrapped into [0, L)^2
    images: np.ndarray  # (N, 2) int64 image counts (box.py)
    nonaffine_velocity: np.ndarray  # (N, 2) float64 w = v - u(y) of the last step (the warm start)
    step: int  # steps since the start of shear; strain = step * spec.strain_per_step

    @property
    def velocities(self) -> np.ndarray:
        """The old name of ``nonaffine_velocity`` (read and write), kept for existing callers."""
        return self.nonaffine_velocity

    @velocities.setter
    def velocities(self, value: np.ndarray) -> None:
        self.nonaffine_velocity = value

    def copy(self) -> "State":
        return State(self.positions.copy(), self.images.copy(), self.nonaffine_velocity.copy(), int(self.step))

    @classmethod
    def at_rest(cls, positions: np.ndarray, step: int = 0) -> "State":
        """A state with zero image counts and nonaffine velocity (e.g. a fresh packing)."""
        positions = np.array(positions, dtype=np.float64)
        return cls(positions, np.zeros(positions.shape, dtype=np.int64), np.zeros_like(positions), int(step))


def _dt_text(spec: SimulationSpec) -> str:
    used = "" if abs(spec.dt_used - spec.dt) <= 1e-9 * spec.dt else f" (step taken {spec.dt_used:g})"
    return f"dt={spec.dt:g}{used}"


def strain(spec: SimulationSpec, state: State) -> float:
    """Total strain of a state: exactly ``state.step * spec.strain_per_step``."""
    return state.step * spec.strain_per_step


class Integrator:
    """Advances a `State` of these disks (radii (N,), box side L) under ``spec``'s shear."""

    def __init__(self, spec: SimulationSpec, radii: np.ndarray, box_length: float, *, skin: float = neighbors.DEFAULT_SKIN):
        """The contact solve's preconditioner is ``spec.preconditioner``: "gauss-seidel",
        "two-level" or "jacobi" (`polyshear.solve`; what each costs: docs/performance.md)."""
        radii = np.ascontiguousarray(radii, dtype=np.float64)
        if radii.ndim != 1 or len(radii) != spec.n:
            raise InputError(f"radii must have shape ({spec.n},) (got {radii.shape})")
        if not (np.all(np.isfinite(radii)) and np.all(radii > 0)):
            raise InputError("radii must be finite and > 0")
        box_length = float(box_length)
        if not (math.isfinite(box_length) and box_length > 0):
            raise InputError(f"box_length must be finite and > 0 (got {box_length})")
        neighbors.check_box(radii, box_length, skin)
        self.spec = spec
        self.radii = radii
        self.box_length = box_length
        self.skin = float(skin)
        self.law = law_code(spec.contact_law)
        self.contact_model = spec.dissipation == "contact"
        self._model = solve.Model(radii, box_length, self.law, float(spec.background_drag), float(spec.strain_rate))
        self._stepping = Stepping(neighbors.size_rank(radii), self.skin, float(radii.max()),
                                  float(spec.strain_per_step), float(spec.dt_used), self.contact_model)
        self._space = solve.workspace(spec.preconditioner, len(radii), box_length)  # no per-step allocation
        self._spare = np.zeros((len(radii), 2))  # the step loop's second velocity buffer
        self.solver_iterations = 0  # total CG iterations of the last advance call (contact model)
        # solver choices, switchable only to measure what each buys (benchmarks/bench_simulate.py)
        self.warm_start = True
        self.jacobi = True
        self.rebuilds = 0  # neighbour-list builds in the last advance call
        self._kept = None  # the list of the last call, reused while it stays valid (`_kept_for`)
        self._no_pairs = (np.zeros(1, dtype=np.int64), np.empty(0, dtype=np.uint32), np.empty(0, dtype=np.uint32),
                          solve.pair_buffers(0))
        self._observed_w, self._disk = np.zeros((len(radii), 2)), np.zeros(len(radii))  # advance(observe=True)
        self._primed, self._primed_iterations = None, 0  # (warm start, settings) the observed w is valid for

    # -- the step loop -------------------------------------------------------------------
    def advance(self, state: State, n_steps: int, observe: bool = False) -> Observables | None:
        """Advance ``state`` in place by ``n_steps`` steps of ``spec.dt_used`` (see module doc).

        ``observe``: also return `observe` of the state reached, computed in the same
        kernel call (the same bits; what a run records at each sample)."""
        self._check(state)
        n_steps = int(n_steps)
        if n_steps < 0:
            raise InputError(f"n_steps must be >= 0 (got {n_steps})")
        if n_steps == 0:
            return self.observe(state) if observe else None
        spec = self.spec
        kept = self._kept_for(state)
        pairs = kept.pairs if kept is not None else self._no_pairs
        settings = self._settings()
        primed = self._primed  # the last observation's w is this state's next step (`step_loop`)
        primed = primed is not None and kept is not None and primed[1] == settings and np.array_equal(
            primed[0], state.nonaffine_velocity)
        self._primed = None
        status, done, iterations, rebuilds, pairs, build_step, drift, seen = _advance_kernel(
            state.positions, state.images, state.nonaffine_velocity, int(state.step), n_steps, self._model,
            self._stepping, settings, self._space, self._spare, pairs,
            kept.build_step if kept is not None else -1, kept.drift if kept is not None else 0.0,
            bool(observe), self._observed_w, self._disk, primed, self._primed_iterations)
        state.step = int(state.step) + int(done)
        self.solver_iterations = int(iterations)
        self.rebuilds = int(rebuilds)
        # the list stays valid for the state the loop leaves (the bound covers every good step)
        self._kept = _Kept(pairs, int(build_step), float(drift), int(state.step), state.positions.copy())
        if status:
            raise UnstableError(
                f"the run went unstable at strain {strain(spec, state):.6g} with {_dt_text(spec)}"
                f" ({_REASONS[status]}): use a smaller --dt"
            )
        if observe:
            if seen[0] == 0 and seen[7] == 0:  # taken by the next step if it starts from this state
                self._primed, self._primed_iterations = (state.nonaffine_velocity.copy(), settings), int(seen[8])
            return self._observables(seen)
        return None

    # -- observables -----------------------------------------------------------------------
    def forces(self, state: State) -> np.ndarray:
        """Contact forces F_i (N, 2) at this state."""
        return self._observe(state)[0]

    def potential_energy(self, state: State) -> float:
        """Elastic energy per particle, Σ_pairs U / N (forces module docstring)."""
        return self._observe(state)[1]

    def shear_stress(self, state: State) -> float:
        """Contact part of the Cauchy shear stress σ_xy = -(1/L²) Σ x_ij F_ij,y (> 0 in steady shear)."""
        return self._observe(state)[2]

    def observe(self, state: State, jump: bool = True) -> Observables:
        """Energy, contact stress and the energy balance (`polyshear.dissipation`) at this state.

        One neighbour build and, in the contact model, one velocity solve warm-started from
        ``state.nonaffine_velocity``: w is bit for bit the one the next step of `advance`
        takes, and the energy and stress those of `potential_energy` and `shear_stress`.
        ``jump=False`` drops the Lees–Edwards velocity jump (only to show that it matters).
        """
        energy, stress, power, _ = self._power(state, jump)
        return Observables(energy, stress, *power)

    def _observables(self, seen) -> Observables:
        """`Observables` from the sums of `dissipation.observe_kernel` (status first)."""
        status, energy, virial_xy, contact, drag, viscous_virial, *_ = seen
        if status:
            raise UnstableError(f"{_REASONS[status]} at this state with {_dt_text(self.spec)}")
        n = len(self.radii)
        stress = -virial_xy / self.box_length**2
        power = dissipation.power(stress, contact, drag, viscous_virial, n, self.box_length, float(self.spec.strain_rate))
        return Observables(energy / n, stress, *power)

    def disk_dissipation(self, state: State, jump: bool = True) -> np.ndarray:
        """Per-disk dissipation (N,) of the step from this state (`polyshear.dissipation`);
        it sums to N·(dissipation_contact + dissipation_drag) of `observe`."""
        return self._power(state, jump)[3]

    def _power(self, state: State, jump: bool):
        self._check(state)
        s = box.offset(strain(self.spec, state), self.box_length)
        n = len(self.radii)
        w, disk = np.zeros_like(state.positions), np.zeros(n)
        status, energy, virial_xy, contact, drag, viscous_virial, *_ = dissipation.observe_kernel(
            state.positions, state.nonaffine_velocity, s, self._model, self._stepping, self._pairs_at(state, s),
            self._settings(), self._space, w, disk, bool(jump))
        if status:
            raise UnstableError(f"{_REASONS[status]} at this state with {_dt_text(self.spec)}")
        stress = -virial_xy / self.box_length**2
        power = dissipation.power(stress, contact, drag, viscous_virial, n, self.box_length, float(self.spec.strain_rate))
        return energy / n, stress, power, disk

    def nonaffine_velocity(self, state: State) -> tuple[np.ndarray, int]:
        """(w (N, 2), CG iterations) of the step from this state, as `advance` computes it:
        the contact solve warm-started from ``state.nonaffine_velocity``; mean-field w = F/b, 0 iterations."""
        self._check(state)
        s = box.offset(strain(self.spec, state), self.box_length)
        w = np.zeros_like(state.positions)
        status, it = _velocities_once(state.positions, state.nonaffine_velocity, s, self._model, self._stepping,
                                      self._pairs_at(state, s), self._settings(), self._space, w)
        if status:
            raise UnstableError(f"{_REASONS[status]} at this state with {_dt_text(self.spec)}")
        return w, int(it)

    def contact_system(self, state: State) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The contact solve's system at this state, as the step assembles it: diagonal
        b0 + z_i (N,), right-hand side (N, 2) and the touching pairs (i, j), i < j, in
        list order (m, 2) int64, the matrix being diag - adjacency (module doc)."""
        self._check(state)
        s = box.offset(strain(self.spec, state), self.box_length)
        _, partners, first, _ = self._pairs_at(state, s)
        n = len(self.radii)
        diag, rhs = np.empty(n), np.empty((n, 2))
        contact_i, contact_j = np.empty(len(partners), np.uint32), np.empty(len(partners), np.uint32)
        xy = np.ascontiguousarray(state.positions.T)
        _, m = solve.contact_system(xy[0], xy[1], first, partners, self._model, s, np.empty((5, forces_module.BLOCK)),
                                    diag, rhs, contact_i, contact_j)
        return diag, rhs, np.stack([contact_i[:m], contact_j[:m]], axis=1).astype(np.int64)

    def _observe(self, state: State):
        self._check(state)
        s = box.offset(strain(self.spec, state), self.box_length)
        pairs = self._pairs_at(state, s)
        forces = np.empty_like(state.positions)
        _, energy, virial_xy, _ = system_forces_jit(state.positions, self.radii, self.box_length, s, pairs[0], pairs[1],
                                              self.law, forces)
        return forces, energy / len(self.radii), -virial_xy / self.box_length**2

    def _kept_for(self, state: State):
        """The kept list if ``state`` is the one the last call left (same step, same positions), else None."""
        kept = self._kept
        if kept is not None and kept.step == int(state.step) and np.array_equal(kept.positions, state.positions):
            return kept
        return None

    def _pairs_at(self, state: State, shift: float):
        """A pair list holding every contact of ``state``: the kept one while the rebuild
        bound allows (the step loop's own test), else a fresh one, which is then kept.
        The forces and the solve only use the touching pairs in sorted order, so either
        gives the same bits (module doc)."""
        kept = self._kept_for(state)
        if kept is not None:
            sheared = (kept.step - kept.build_step) * self._stepping.strain_per_step
            if sheared * (2.0 * self._stepping.r_max + 2.0 * kept.drift) + 2.0 * kept.drift < self.skin:
                return kept.pairs
        row_start, partners = neighbors.build_kernel(state.positions, self.radii, self._stepping.rank,
                                                     self.box_length, shift, self.skin)
        count = len(partners)
        pairs = (row_start, partners, neighbors.row_of_pairs(row_start), solve.pair_buffers(count + count // 8))
        self._kept = _Kept(pairs, int(state.step), 0.0, int(state.step), state.positions.copy())
        return pairs

    def _settings(self) -> solve.Settings:
        return solve.settings(self.spec.preconditioner, self.spec.solver_tolerance, MAX_SOLVER_ITERATIONS,
                              warm_start=self.warm_start, jacobi=self.jacobi)

    def _check(self, state: State) -> None:
        n = len(self.radii)
        for name, dtype in (("positions", np.float64), ("images", np.int64), ("nonaffine_velocity", np.float64)):
            a = getattr(state, name)
            if not (isinstance(a, np.ndarray) and a.shape == (n, 2) and a.dtype == dtype and a.flags.c_contiguous):
                raise InputError(f"state.{name} must be a C-contiguous ({n}, 2) {np.dtype(dtype).name} array")
        if not np.all(np.isfinite(state.positions)):
            raise InputError("state.positions must be finite")
        if int(state.step) < 0:
            raise InputError(f"state.step must be >= 0 (got {state.step})")
