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
  default), two-level or Jacobi (all in `polyshear.solve`),
  warm-started from the previous step's w (``State.nonaffine_velocity``), to relative residual
  ``spec.solver_tolerance`` (‖r‖ <= tol·‖rhs‖). Only touching pairs enter, in list order;
  the system is assembled in the same pass over the list as the forces.

Measured choices (benchmarks/bench_simulate.py, N = 2500, α = 10, φ = 0.93):
- tolerance (default 1e-3 since 0.3, 1e-4 before; see `polyshear.spec`): at dt = 0.4,
  2.9 Gauss–Seidel CG iterations per step at N = 2500 (1e-4: 8.9; 5e-4: 4.2; interleaved,
  from a sheared state), and the contact step costs 4.2x a mean-field step (1e-4: 8.1x;
  5e-4: 5.0x; at 1e-3 3.9-4.3x for N = 1000 to 40 000, and 4.4-4.8x in table 1, which
  starts from rest). One frame's (Δγ = 0.005) nonaffine displacements differ from a
  1e-10 solve by 2.3e-3 of their rms at 1e-3 (5e-4: 1.2e-3; 1e-4: 2.2e-4; 1e-6: 1.1e-5
  at 2.4x the cost of 1e-4; benchmarks table 4).
  `polyshear.paired` measures what that does to the outputs from the same recorded
  states (60 windows of a paper-scale run, dt = 0.4, against 1e-10): 1e-3 changes
  ⟨Δr²_NA⟩(R) by 8.5e-5 relative and ⟨A₂,far⟩(R) by 2.3e-6 at α = 10 (bidisperse: 2.5e-4
  and 3e-8), each about its own paired noise and under 5 % of one full run's statistical
  error (1.2e-2 and 5.9e-5; bidisperse 5.4e-3 and 9e-6); 1e-4 changes them by 5e-6 and
  1.6e-7. The time step's own change at dt = 0.4 (against 0.05) is 5.3e-4 and 3.4e-7
  (paired noise 3.4e-7). At smaller dt the warm start often passes the test untouched
  (dt = 0.05: 0.8 iterations per step), yet the change is no larger: at dt = 0.05 / 0.1 /
  0.2, 1e-3 changes the bidisperse ⟨Δr²_NA⟩(R) by 3.7 / 3.1 / 3.2e-4 and ⟨A₂,far⟩ by
  at most 4e-8, and at α = 10 and dt = 0.05 by 5.3e-5 and 1.9e-6 (docs/paper.md).
- at 1e-4 the warm start cuts iterations 24 -> 7.7 (Gauss–Seidel, table 4; under Jacobi
  54 -> 8 at dt = 0.1), the Jacobi preconditioner 24 -> 17, Gauss–Seidel to 7.7. Where
  the remaining iterations go at 1e-4 (table 4d): to the steps whose contact set changed, 70 % of
  them at N = 2500 and dt = 0.4 (23 % at dt = 0.1, 99 % at N = 10 000). A contact that
  forms or breaks switches a drag on or off, which puts a dipole into the residual whose response
  reaches far: 9.9 iterations on those steps, 6.8 on the others. Better starts were
  measured and left out, as none pays at the default dt and N >= 10 000:
  - extrapolating, 2 w_{n-1} - w_{n-2}: the jump in w at a contact change does not repeat,
    so a fixed step overshoots; two-level iterations went 10.0 -> 9.8 at dt = 0.4 (no
    faster) and 5.7 -> 4.1 at dt = 0.1 (1.19x).
  - the A-norm-best step along the last change, w_n + c (w_n - w_{n-1}) with c = dᵀr / dᵀAd
    per column: 8.97 -> 8.03 iterations at N = 2500 (dt = 0.1: 4.27 -> 2.93), 10.37 -> 9.97 at
    10 000. In the kernel (sums over disks and contacts, one more pass over the contacts,
    and w_{n-1} kept in the state and checkpoint) the step was 1.049x / 1.146x as fast at
    N = 2500, dt = 0.4 / 0.1, and 0.980x / 0.965x at N = 10 000 / 40 000, dt = 0.4
    (interleaved, medians of ratios). One coefficient per 16 <R> block: 7.62 and 8.96
    iterations, but a block Gram matrix to build and solve every step; the last three
    changes: 7.47 and 9.65.
  - a bound: adding the exact response to the step's new and lost contacts still leaves
    5.0 iterations at N = 2500, dt = 0.4 (7.2 at 10 000). With ~108 µs before the first
    iteration and ~27 µs per iteration (below) that is ~6x a mean-field step, so no start
    brings the contact step to 5x at this tolerance and dt.
  - A itself only changes when a contact forms or breaks (b = 1 for any overlap), by
    ±(e_i - e_j)(e_i - e_j)ᵀ, so a sparse LDLᵀ factor could be kept exact by rank-1
    updates and replace CG. Measured in Numba on SuperLU's minimum-degree ordering
    (N = 2500: 31 000 entries in L; 10 000: 165 000): the two triangular solves take 118
    and 695 µs, an update or downdate 9.6 and 42 µs (drift 6e-16 after 800). That is a
    step of ~200 µs at N = 2500, ~5x mean-field, before ordering and factoring anew at
    every list build (a geometric nested dissection doubled the fill) and with bits that
    depend on where the factor was built; left out.
- the preconditioner. Symmetric Gauss–Seidel (SSOR at ω = 1, disk-index order) is the
  default since version 0.2. At 1e-3 (table 1, N = 1000 / 2500 / 10 000 / 40 000) it
  takes 2.5 / 2.8 / 2.9 / 2.6 iterations, and the step is 1.30 / 1.37 / 1.73 / 1.45x as
  fast as under two-level (4.2-4.8 iterations) and 1.01 / 1.17 / 1.24 / 1.01x as fast as
  under Jacobi (5.1-6.1), and its frame error (2.3e-3) lies between two-level's (9.4e-4)
  and Jacobi's (3.1e-3; table 4). At 1e-4, in interleaved runs at dt = 0.4 it took 7.1 / 8.9 / 10.4 /
  9.4 CG iterations per step at N = 1000 / 2500 / 10 000 / 40 000, against 9.4 / 10.8 /
  12.0 / 11.2 for two-level, and the step was 1.23 / 1.14 / 1.14 / 1.14x as fast (at
  N = 2500 and dt = 0.1: 3.9 against 5.9 iterations, 1.27x). Each iteration is two
  passes over the contacts and three over the disks, 27.5 µs at N = 2500 (the triangular
  solves 9.4 and 8.0 µs), about what a two-level iteration costs, and it needs no coarse
  matrix. Measured on states from two-level runs it looked better than it is (6.3
  against 9.4 iterations): the error a Gauss–Seidel solve leaves behind is smoother, and
  the next step starts from it. Correcting that warm start on the coarse blocks first
  (an exact-ish coarse solve of its residual) left 8.1 instead of 8.4 iterations, not
  worth its cost; a V-cycle (Gauss–Seidel smoothing around the coarse solve) needs 3-5
  iterations on those states but each costs two Gauss–Seidel iterations; SSOR at
  ω = 1.2 took 8.5 instead of 8.8 iterations, each dearer (one more term in two passes).
  Incomplete-Cholesky pivots in place of D (M = (P+L) P⁻¹ (P+U), the same passes, one
  more to form P and one more term in the forward solve): 8.09 instead of 8.55 iterations
  with P_i = d_i - Σ_{k<i~k} 1/P_k, and worse with the row sums kept (modified IC: 28.8;
  relaxed at 0.9 / 0.95: 10.0 / 11.4), too little to pay for the pass.
- iterations grow with N (Jacobi cannot reach long-wavelength modes: 8 at N = 2500,
  11-13 at 10 000, 15-20 at 40 000). ``preconditioner="two-level"`` (a `SimulationSpec` field)
  adds a coarse correction over square blocks of side 8 <R> (`polyshear.solve.two_level`; A_c =
  Pᵀ A P rebuilt every step, one symmetric Gauss–Seidel sweep pair as coarse solve):
  5.3-5.8 / 7.0 / 8.3-9.9 iterations at N = 2500 / 10 000 / 40 000, but each costs more
  (building A_c ~3 fine CG iterations, a coarse correction ~1 contact pass). At dt = 0.1
  that made the step 0.88-0.95x as fast at N = 2500, 0.9-1.08x at 10 000 and 1.0-1.2x at
  40 000; at the default dt = 0.4 the warm start helps less (Jacobi 20, two-level 11
  iterations per step on a sheared α = 10 packing) and the step is 1.37x (α = 10) and
  1.30x (α = 2) as fast at N = 2500, 1.04-1.22x at N = 3098 (interleaved runs of 2000
  steps, medians of 5). It is also the more accurate at equal tolerance (paired windows:
  ⟨A₂,far⟩ changes 9e-8 against Jacobi's 2.4e-7), so it was the default until 0.2. It falls back to
  Jacobi below 8 blocks per side (L < 64 <R>), and for a step whose coarse rows overflow.
- cost of a contact step at 1e-4 (Gauss–Seidel, N = 2500, interleaved with mean-field at dt =
  0.1 / 0.2 / 0.4): 211 / 261 / 345 µs at 3.9 / 6.0 / 8.9 CG iterations, i.e. ~108 µs
  before the first iteration (forces and system in one pass, the transposed contacts,
  the CG set-up: 2.7 mean-field steps) and ~27 µs per iteration; 5.7 / 7.0 / 8.4x a
  mean-field step (two-level: 7.2 / 8.7 / 9.6x at 5.9 / 8.3 / 10.8 iterations; under
  0.1.0, before the system moved into the force pass, 6.8 / 8.1 / 9.5x). At the default
  1e-3 and dt = 0.4: 178-184 µs at 2.8-2.9 iterations, 4.2x.
- b0/b = 0.01: the background drag takes 0.8 % of the dissipated power (b0/b = 0.1:
  6 %, 0.001: 0.08 %), so the paper's relative-velocity dissipation dominates, and the
  solve costs the same within noise from 0.1 to 0.001 (6.3 -> 8.7 CG iterations).
- stability: from a relaxed packing (N = 1000, durian law) 3000 steps run at dt = 1.0
  (mean-field) and dt = 1.4 (contact, Gauss–Seidel); dt = 1.4 (at step 8) and 2.0 (at
  step 1598) respectively blow up (benchmarks table 5; under two-level the contact model
  ran at 2.0 and blew up at 2.8). The default dt = 0.4 is 2.5x (mean-field) and 3.5x
  (contact) inside the limit.

Step n (strain γ_n = n·spec.strain_per_step, offset s_n): forces at (positions, s_n),
then r_i += dt (u(y_i) + w_i), then the strain becomes γ_{n+1} (n_x += n_y when it
crosses an integer, see `box.advance_strain`) and positions are wrapped with s_{n+1}.

Neighbours: a half Verlet list (`polyshear.neighbors`) rebuilt at the start of every
``advance`` call and whenever the rebuild bound (affine + nonaffine motion since the
build, the nonaffine part bounded by Σ_steps dt max_i |w_i|) reaches the skin. Forces and the solve only use the overlapping pairs, summed in
the list's sorted order, so the bits do not depend on when the list was built:
``advance(s, a); advance(s, b)`` equals ``advance(s, a + b)`` bit for bit.

Failure: on non-finite velocities, a step that moves a disk more than
``MAX_STEP_DISPLACEMENT``, an overlap beyond ``MAX_OVERLAP``·σ_ij or a solve that does
not converge, `advance` stops *before* that step (the state stays finite, at the last
good step) and raises `UnstableError` naming dt.

Arrays: positions (N, 2) float64 in [0, L)², images (N, 2) int64, velocities (N, 2)
float64 (w of the last step).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numba
import numpy as np

from polyshear import box, neighbors, solve
from polyshear import forces as forces_module
from polyshear.errors import InputError
from polyshear.forces import law_code, pair_forces
from polyshear.solve.dispatch import DEEP_OVERLAP, NOT_CONVERGED
from polyshear.spec import SimulationSpec

MAX_STEP_DISPLACEMENT = 0.25  # <R> per step: far beyond quasi-static motion (~γ̇ dt <R>)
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

    # -- the step loop -------------------------------------------------------------------
    def advance(self, state: State, n_steps: int) -> None:
        """Advance ``state`` in place by ``n_steps`` steps of ``spec.dt_used`` (see module doc)."""
        self._check(state)
        n_steps = int(n_steps)
        if n_steps < 0:
            raise InputError(f"n_steps must be >= 0 (got {n_steps})")
        if n_steps == 0:
            return
        spec = self.spec
        status, done, iterations, rebuilds = _advance_kernel(
            state.positions, state.images, state.nonaffine_velocity, int(state.step), n_steps, self._model,
            self._stepping,
            self._settings(), self._space, self._spare)
        state.step = int(state.step) + int(done)
        self.solver_iterations = int(iterations)
        self.rebuilds = int(rebuilds)
        if status:
            raise UnstableError(
                f"the run went unstable at strain {strain(spec, state):.6g} with {_dt_text(spec)}"
                f" ({_REASONS[status]}): use a smaller --dt"
            )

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

    def nonaffine_velocity(self, state: State) -> tuple[np.ndarray, int]:
        """(w (N, 2), CG iterations) of the step from this state, as `advance` computes it:
        the contact solve warm-started from ``state.nonaffine_velocity``; mean-field w = F/b, 0 iterations."""
        self._check(state)
        s = box.offset(strain(self.spec, state), self.box_length)
        w = np.zeros_like(state.positions)
        status, it = _velocities_once(state.positions, state.nonaffine_velocity, s, self._model, self._stepping,
                                      self._settings(), self._space, w)
        if status:
            raise UnstableError(f"{_REASONS[status]} at this state with {_dt_text(self.spec)}")
        return w, int(it)

    def contact_system(self, state: State) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The contact solve's system at this state, as the step assembles it: diagonal
        b0 + z_i (N,), right-hand side (N, 2) and the touching pairs (i, j), i < j, in
        list order (m, 2) int64, the matrix being diag - adjacency (module doc)."""
        self._check(state)
        s = box.offset(strain(self.spec, state), self.box_length)
        row_start, partners = neighbors.build_kernel(state.positions, self.radii, self._stepping.rank,
                                                     self.box_length, s, self.skin)
        first = neighbors.row_of_pairs(row_start)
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
        pairs = neighbors.build_kernel(state.positions, self.radii, self._stepping.rank, self.box_length, s,
                                       self.skin)
        forces = np.empty_like(state.positions)
        _, energy, virial_xy, _ = pair_forces(state.positions, self.radii, self.box_length, s, pairs[0], pairs[1],
                                              self.law, forces)
        return forces, energy / len(self.radii), -virial_xy / self.box_length**2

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


@numba.njit(cache=True, inline="always")
def _offset(gamma, box_length):
    """`box.offset` for kernels (same formula)."""
    s = box_length * (gamma - math.floor(gamma))
    return s if s < box_length else 0.0


@numba.njit(cache=True)
def _velocities_once(positions, warm, shift, model, stepping, settings, space, w):
    """w (N, 2) of one step from these positions (a fresh pair list); returns (status, iterations)."""
    row_start, partners = neighbors.build_kernel(positions, model.radii, stepping.rank, model.box_length, shift,
                                                 stepping.skin)
    first = neighbors.row_of_pairs(row_start)
    buffers = solve.pair_buffers(partners.shape[0])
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


@numba.njit(cache=True, error_model="numpy")
def _advance_kernel(positions, images, velocities, step0, n_steps, model, stepping, settings, space, spare):
    """The whole step loop. Returns (status, steps done, CG iterations, list builds).

    ``model`` a `solve.Model`, ``stepping`` a `Stepping`, ``settings`` and ``space`` the
    solve's (`polyshear.solve.workspace`), ``spare`` (N, 2) the second velocity buffer.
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
    build_step = step0
    builds = 0
    iterations = 0
    # bound on the nonaffine displacement of any disk since the build: Σ_steps dt max_i |w_i|
    # (no per-disk bookkeeping: as few rebuilds as the exact per-disk maximum, docs/performance.md)
    max_drift = 0.0
    row_start, partners = neighbors.build_kernel(positions[:0], radii[:0], rank[:0], box_length, 0.0, skin)
    first = neighbors.row_of_pairs(row_start)
    buffers = solve.pair_buffers(0)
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
        shift = _offset(gamma, box_length)
        # rebuild when affine + nonaffine motion since the build could reach the skin
        sheared = (step - build_step) * strain_per_step
        if k == 0 or sheared * (2.0 * r_max + 2.0 * max_drift) + 2.0 * max_drift >= skin:
            if k > 0:
                _store_rows(xy, positions)
            row_start, partners = neighbors.build_kernel(positions, radii, rank, box_length, shift, skin)
            first = neighbors.row_of_pairs(row_start)
            if partners.shape[0] > buffers.contact_i.shape[0]:
                buffers = solve.pair_buffers(partners.shape[0] + partners.shape[0] // 8)
            build_step = step
            builds += 1
            max_drift = 0.0
        if stepping.contact_model:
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
        outside, status = _move_checked(xy, xy_next, spare, dt, rate, box_length, max_step2 / (dt * dt), squares)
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
        new_shift = _offset(new_gamma, box_length)
        if outside:
            for i in range(n):  # rare: only then the image counts are touched
                x = xy[0, i]
                y = xy[1, i]
                if not (0.0 <= x < box_length and 0.0 <= y < box_length):
                    x, y, images[i, 0], images[i, 1] = box.wrap_one(x, y, images[i, 0], images[i, 1], box_length,
                                                                    new_shift)
                    xy[0, i] = x
                    xy[1, i] = y
        max_drift += dt * math.sqrt(_largest(squares, largest_bits))
    _store_rows(xy, positions)
    velocities[:, :] = last  # w of the last good step, whichever buffer holds it (a no-op if the state's)
    return status, done, iterations, builds


@numba.njit(cache=True)
def _store_rows(xy, positions):
    for i in range(positions.shape[0]):
        positions[i, 0] = xy[0, i]
        positions[i, 1] = xy[1, i]


@numba.njit(cache=True, error_model="numpy")
def _largest(squares, scratch):
    """max of ``squares`` (N,) (finite, >= 0), for the rebuild bound: the largest bit
    pattern read as int64, which orders non-negative doubles as their values do; an integer
    maximum vectorises (a float one did not: 1.1 µs at N = 2500 as four running maxima,
    2.9 µs as one). ``scratch`` (1,) int64."""
    bits = squares.view(np.int64)
    best = 0
    for i in range(bits.shape[0]):
        best = max(best, bits[i])
    scratch[0] = best
    return scratch.view(np.float64)[0]


@numba.njit(cache=True, error_model="numpy")
def _move_checked(xy, xy_next, w, dt, rate, box_length, limit2, squares):
    """xy_next = xy + dt (u(y) + w) on x, y rows, |w_i|² into ``squares`` (N,); returns
    (whether a disk left [0, L)², status): status 0 if every |w_i|² <= limit2, else 1 (some
    w non-finite) or 2 (too fast), and then xy_next is to be ignored.

    One pass over flat views, with the check (a count, no running maximum): the move,
    the check and the copy of w into the state were three passes and 4.3 + 1.5 + 0.9 µs
    at N = 2500 (w[i, 0] indexing did not vectorise).
    """
    n = xy.shape[1]
    flat_w = w.reshape(2 * n)
    x = xy[0]
    y = xy[1]
    x_next = xy_next[0]
    y_next = xy_next[1]
    outside = 0
    bad = 0
    for i in range(n):
        wx = flat_w[2 * i]
        wy = flat_w[2 * i + 1]
        square = wx * wx + wy * wy
        squares[i] = square
        bad += not square <= limit2  # NaN counts
        new_x = x[i] + dt * (rate * y[i] + wx)
        new_y = y[i] + dt * wy
        outside += (new_x < 0.0) | (new_x >= box_length) | (new_y < 0.0) | (new_y >= box_length)
        x_next[i] = new_x
        y_next[i] = new_y
    if bad:
        for k in range(2 * n):
            if not math.isfinite(flat_w[k]):
                return False, 1
        return False, 2
    return outside > 0, 0
