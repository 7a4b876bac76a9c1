"""The contact solve (`polyshear.solve`): every preconditioned CG against a dense direct solve
of the assembled matrix diag - adjacency, the stopping rule ‖r‖ <= tol·‖rhs‖, the assembly
against the dense reference, and the pieces of the Gauss–Seidel and two-level variants."""

import hypothesis.extra.numpy as hnp
import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import given

import reference
from polyshear import box, dynamics
from polyshear.dynamics import Integrator, State
from polyshear.solve import solve_system, two_level
from polyshear.spec import PRECONDITIONERS, SimulationSpec

BOX = 64.0  # 8 blocks per side: the smallest box where the two-level preconditioner is used
WIDTH = 8.0  # largest |component| of a drawn right-hand side or warm start


def dense(n, contacts, b0):
    """diag - adjacency, written out: b0 + z_i on the diagonal, -1 per contact and side."""
    a = b0 * np.eye(n)
    for i, j in contacts:
        a[i, i] += 1
        a[j, j] += 1
        a[i, j] -= 1
        a[j, i] -= 1
    return a


def vectors(n):
    return hnp.arrays(np.float64, (n, 2), elements=st.floats(-WIDTH, WIDTH, allow_nan=False, allow_subnormal=False)
                       # the stopping rule squares norms: |v| < 1e-154 underflows (no force is that small)
                       .filter(lambda v: v == 0.0 or abs(v) >= 1e-100))


def le_separation(positions, box_length, shift):
    """Lees–Edwards minimum image r_i - r_j of every pair (N, N, 2), plain NumPy."""
    d = positions[:, None, :] - positions[None, :, :]
    rows = np.floor(d[..., 1] / box_length + 0.5)
    d[..., 1] -= rows * box_length
    d[..., 0] -= rows * shift
    d[..., 0] -= np.floor(d[..., 0] / box_length + 0.5) * box_length
    return d


@st.composite
def contact_graphs(draw):
    """Any contact graph: n disks, distinct pairs i < j sorted as the pair list sorts them, b0 > 0."""
    n = draw(st.integers(2, 40))
    pairs = draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda p: p[0] < p[1]),
                         max_size=4 * n))
    contacts = np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)
    b0 = draw(st.sampled_from([1e-3, 1e-2, 1.0]))
    return n, contacts, b0


@st.composite
def sheared_contacts(draw):
    """A geometric contact system in a 64 <R> box under a Lees–Edwards offset: wrapped
    positions and the pairs closer than a cutoff (what the two-level aggregates need)."""
    n = draw(st.integers(8, 120))
    positions = draw(hnp.arrays(np.float64, (n, 2), elements=st.floats(0.0, BOX, exclude_max=True)))
    shift = draw(st.floats(0.0, BOX, exclude_max=True))
    cutoff = draw(st.sampled_from([3.0, 6.0, 10.0]))
    d = le_separation(positions, BOX, shift)
    close = np.hypot(d[..., 0], d[..., 1]) < cutoff
    i, j = np.nonzero(np.triu(close, k=1))
    contacts = np.stack([i, j], axis=1).astype(np.int64)  # row-major: sorted by i, then j
    b0 = draw(st.sampled_from([1e-2, 1.0]))
    return n, contacts, b0, positions, shift


@st.composite
def systems(draw):
    """A contact system with a right-hand side and a warm start (zero or drawn), as
    (n, contacts, b0, rhs, warm, geometry); geometry is (positions, shift) or None."""
    if draw(st.booleans()):
        n, contacts, b0 = draw(contact_graphs())
        geometry = None
    else:
        n, contacts, b0, positions, shift = draw(sheared_contacts())
        geometry = (positions, shift)
    rhs = draw(vectors(n))
    warm = draw(vectors(n)) if draw(st.booleans()) else np.zeros((n, 2))
    return n, contacts, b0, rhs, warm, geometry


def run(system, preconditioner, tol):
    n, contacts, b0, rhs, warm, geometry = system
    diag = np.diag(dense(n, contacts, b0)).copy()
    positions, shift = geometry if geometry is not None else (np.zeros((n, 2)), 0.0)
    return solve_system(diag, rhs, contacts, warm, preconditioner, tol, positions=positions, box_length=BOX,
                        shift=shift)


@pytest.mark.parametrize("preconditioner", PRECONDITIONERS)
@given(system=systems())
def test_every_preconditioner_agrees_with_a_dense_direct_solve(preconditioner, system):
    n, contacts, b0, rhs, _, _ = system
    w, it = run(system, preconditioner, 1e-12)
    assert it >= 0
    exact = np.linalg.solve(dense(n, contacts, b0), rhs)
    np.testing.assert_allclose(w, exact, rtol=0, atol=1e-8 * max(np.abs(exact).max(), 1e-300))


@pytest.mark.parametrize("preconditioner", PRECONDITIONERS)
@given(system=systems(), tol=st.sampled_from([1e-2, 1e-4, 1e-8]))
def test_every_preconditioner_stops_only_when_the_true_residual_meets_the_tolerance(preconditioner, system, tol):
    n, contacts, b0, rhs, _, _ = system
    w, _ = run(system, preconditioner, tol)
    residual = np.linalg.norm(rhs - dense(n, contacts, b0) @ w)
    assert residual <= tol * np.linalg.norm(rhs) * (1 + 1e-6)


@pytest.mark.parametrize("preconditioner", PRECONDITIONERS)
@given(graph=sheared_contacts())
def test_an_exact_warm_start_takes_no_iteration_and_a_zero_rhs_gives_zero(preconditioner, graph):
    n, contacts, b0, positions, shift = graph
    rhs = np.ones((n, 2))
    exact = np.linalg.solve(dense(n, contacts, b0), rhs)
    _, it = run((n, contacts, b0, rhs, exact, (positions, shift)), preconditioner, 1e-6)
    assert it == 0
    w, it = run((n, contacts, b0, np.zeros((n, 2)), np.ones((n, 2)), (positions, shift)), preconditioner, 1e-6)
    assert it == 0 and np.all(w == 0)


@given(graph=sheared_contacts())
def test_the_geometric_systems_use_the_coarse_correction(graph):
    # else the two-level runs above would only have tested its Jacobi fallback
    n, contacts, b0, positions, shift = graph
    diag = np.diag(dense(n, contacts, b0)).copy()
    space = two_level.coarse_space(n, BOX)
    ci, cj = contacts[:, 0].astype(np.uint32), contacts[:, 1].astype(np.uint32)
    assert two_level.build_coarse(np.ascontiguousarray(positions.T), BOX, shift, ci, cj, diag, space)


@given(graph=sheared_contacts())
def test_the_coarse_matrix_is_the_galerkin_product_of_the_contact_matrix(graph):
    n, contacts, b0, positions, shift = graph
    a = dense(n, contacts, b0)
    space = two_level.coarse_space(n, BOX)
    ci, cj = contacts[:, 0].astype(np.uint32), contacts[:, 1].astype(np.uint32)
    assert two_level.build_coarse(np.ascontiguousarray(positions.T), BOX, shift, ci, cj, np.diag(a).copy(), space)
    blocks = len(space.inverse_diag)
    p = np.zeros((n, blocks))
    p[np.arange(n), space.aggregate] = 1.0
    got = np.zeros((blocks, blocks))
    for u in range(blocks):
        got[u, u] = 1.0 / space.inverse_diag[u] if p[:, u].any() else 0.0  # kept inverted
        for k in range(space.slot_count[u]):
            got[u, space.slot_block[u, k]] += space.slot_weight[u, k]
    # a block's diagonal sums its disks' and cancels its inner contacts: rounding of that size
    np.testing.assert_allclose(got, p.T @ a @ p, rtol=0, atol=1e-14 * np.abs(a).sum())


TWO_LEVEL = dict(n=1200, alpha=3.0)  # a box of >= 8 blocks per side (two_level.MIN_GRID)


@pytest.mark.parametrize("fraction", [0.0, 0.71])
def test_the_coarse_matrix_of_a_sheared_packing_is_the_galerkin_product(fraction):
    spec = SimulationSpec(**TWO_LEVEL, dissipation="contact", preconditioner="two-level")
    radii, positions, L = reference.packing(**TWO_LEVEL)
    integ = Integrator(spec, radii, L)
    state = State.at_rest(positions, step=round(fraction / spec.strain_per_step))
    shift = box.offset(dynamics.strain(spec, state), L)
    assert two_level.grid_side(L) >= two_level.MIN_GRID
    diag, _, contacts = integ.contact_system(state)
    n = len(diag)
    space = two_level.coarse_space(n, L)
    ci, cj = contacts[:, 0].astype(np.uint32), contacts[:, 1].astype(np.uint32)
    assert two_level.build_coarse(np.ascontiguousarray(state.positions.T), L, shift, ci, cj, diag, space)
    a, _, _ = reference.contact_system(state.positions, radii, L, shift, spec.strain_rate, spec.background_drag)
    p = np.zeros((n, len(space.inverse_diag)))
    p[np.arange(n), space.aggregate] = 1.0
    expected = p.T @ a @ p
    got = np.zeros_like(expected)
    for u in range(len(got)):
        got[u, u] = 1.0 / space.inverse_diag[u] if p[:, u].any() else 0.0
        for k in range(space.slot_count[u]):
            got[u, space.slot_block[u, k]] += space.slot_weight[u, k]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("fraction", [0.0, 0.29, 0.5, 0.83])
@pytest.mark.parametrize("law", ["durian", "harmonic"])
def test_the_assembled_system_is_the_dense_reference_at_alpha_10(fraction, law):
    spec = SimulationSpec(n=400, alpha=10.0, dissipation="contact", contact_law=law, strain_rate=1e-3)
    radii, positions, box_length = reference.packing(n=400, alpha=10.0)
    integ = Integrator(spec, radii, box_length)
    state = State.at_rest(positions, step=round(fraction / spec.strain_per_step))
    diag, rhs, contacts = integ.contact_system(state)
    matrix = np.diag(diag)
    matrix[contacts[:, 0], contacts[:, 1]] -= 1
    matrix[contacts[:, 1], contacts[:, 0]] -= 1
    shift = box.offset(dynamics.strain(spec, state), box_length)
    a, rhs_v, affine = reference.contact_system(positions, radii, box_length, shift, spec.strain_rate,
                                                spec.background_drag, law)
    np.testing.assert_array_equal(matrix, a)
    assert np.all(contacts[:, 0] < contacts[:, 1]) and np.all(np.diff(contacts[:, 0]) >= 0)
    np.testing.assert_allclose(rhs, rhs_v - a @ affine, rtol=0, atol=1e-12)  # written for w = v - u


@pytest.mark.parametrize("preconditioner", PRECONDITIONERS)
def test_every_preconditioner_solves_a_sheared_packing_as_the_dense_reference(preconditioner):
    spec = SimulationSpec(**TWO_LEVEL, dissipation="contact", preconditioner=preconditioner, solver_tolerance=1e-12,
                          strain_rate=1e-3)
    radii, positions, L = reference.packing(**TWO_LEVEL)
    state = State.at_rest(positions, step=round(0.41 / spec.strain_per_step))
    w, iterations = Integrator(spec, radii, L).nonaffine_velocity(state)
    assert iterations > 0
    shift = box.offset(dynamics.strain(spec, state), L)
    v = reference.contact_velocities(state.positions, radii, L, shift, spec.strain_rate, spec.background_drag)
    affine = np.zeros_like(v)
    affine[:, 0] = spec.strain_rate * state.positions[:, 1]
    np.testing.assert_allclose(w + affine, v, rtol=0, atol=1e-9 * np.abs(v).max())


def test_gauss_seidel_and_two_level_need_fewer_iterations_than_jacobi_on_a_sheared_packing():
    spec = SimulationSpec(**TWO_LEVEL, dissipation="contact")
    radii, positions, box_length = reference.packing(**TWO_LEVEL)
    runs = {}
    for name in PRECONDITIONERS:
        integ = Integrator(spec.replace(preconditioner=name), radii, box_length)
        state = State.at_rest(positions)
        integ.advance(state, 200)
        integ.advance(state, 100)
        runs[name] = integ.solver_iterations
    assert 0 < runs["gauss-seidel"] < 0.8 * runs["jacobi"]
    assert 0 < runs["two-level"] < runs["jacobi"]


def test_two_level_without_positions_is_refused():
    from polyshear.errors import InputError

    with pytest.raises(InputError, match="two-level"):
        solve_system(np.ones(3), np.zeros((3, 2)), np.zeros((0, 2)), np.zeros((3, 2)), "two-level", 1e-6)
