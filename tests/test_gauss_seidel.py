import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import given

import reference
from polyshear import box, dynamics
from polyshear.solve import gauss_seidel, workspace
from polyshear.dynamics import Integrator, State
from polyshear.spec import SimulationSpec


@st.composite
def contact_graphs(draw):
    """A random contact system: n disks, distinct pairs i < j sorted as the pair list
    sorts them, b0 > 0, a right-hand side and a warm start."""
    n = draw(st.integers(2, 40))
    pairs = draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda p: p[0] < p[1]),
                         max_size=4 * n))
    pairs = np.array(sorted(pairs), dtype=np.uint32).reshape(-1, 2)
    seed = draw(st.integers(0, 2**31 - 1))
    b0 = draw(st.sampled_from([1e-3, 1e-2, 1.0]))
    return n, pairs, b0, np.random.default_rng(seed)


def dense(n, pairs, b0):
    a = b0 * np.eye(n)
    for i, j in pairs:
        a[i, i] += 1
        a[j, j] += 1
        a[i, j] -= 1
        a[j, i] -= 1
    return a


def solve(n, pairs, b0, rhs, warm, tol, max_iter=10_000):
    contact_i, contact_j = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    by_j_i, by_j_j = np.empty_like(contact_i), np.empty_like(contact_j)
    gauss_seidel.transpose(contact_i, contact_j, n, np.empty(n + 1, np.int64), by_j_i, by_j_j)
    diag = np.diag(dense(n, pairs, b0)).copy()
    w = warm.copy()
    it = gauss_seidel.solve_gauss_seidel(contact_i, contact_j, by_j_i, by_j_j, diag, rhs, w,
                                         workspace("gauss-seidel", n, 10.0), tol, max_iter)
    return w, it


@given(contact_graphs())
def test_transpose_groups_the_same_contacts_by_their_second_disk(graph):
    n, pairs, _, _ = graph
    by_j_i, by_j_j = np.empty(len(pairs), np.uint32), np.empty(len(pairs), np.uint32)
    gauss_seidel.transpose(np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1]), n,
                           np.empty(n + 1, np.int64), by_j_i, by_j_j)
    assert np.all(np.diff(by_j_j.astype(np.int64)) >= 0)
    assert sorted(zip(by_j_i.tolist(), by_j_j.tolist())) == sorted(map(tuple, pairs.tolist()))


@given(contact_graphs())
def test_solve_agrees_with_a_dense_direct_solve(graph):
    n, pairs, b0, rng = graph
    rhs = rng.normal(size=(n, 2))
    w, it = solve(n, pairs, b0, rhs, rng.normal(size=(n, 2)), 1e-12)
    assert it >= 0
    a = dense(n, pairs, b0)
    np.testing.assert_allclose(w, np.linalg.solve(a, rhs), rtol=0, atol=1e-8 * np.abs(np.linalg.solve(a, rhs)).max())


@given(contact_graphs(), st.sampled_from([1e-2, 1e-4, 1e-8]))
def test_solve_stops_only_when_the_true_residual_meets_the_tolerance(graph, tol):
    n, pairs, b0, rng = graph
    rhs = rng.normal(size=(n, 2))
    w, it = solve(n, pairs, b0, rhs, np.zeros((n, 2)), tol)
    assert it >= 0
    residual = np.linalg.norm(rhs - dense(n, pairs, b0) @ w)
    assert residual <= tol * np.linalg.norm(rhs) * (1 + 1e-6)


def test_an_exact_warm_start_takes_no_iteration_and_a_zero_rhs_gives_zero():
    rng = np.random.default_rng(3)
    n = 30
    pairs = np.array(sorted({(i, j) for i, j in rng.integers(0, n, (80, 2)) if i < j}), dtype=np.uint32)
    a = dense(n, pairs, 0.01)
    rhs = rng.normal(size=(n, 2))
    _, it = solve(n, pairs, 0.01, rhs, np.linalg.solve(a, rhs), 1e-6)
    assert it == 0
    w, it = solve(n, pairs, 0.01, np.zeros((n, 2)), rng.normal(size=(n, 2)), 1e-6)
    assert it == 0 and np.all(w == 0)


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


def test_gauss_seidel_needs_fewer_iterations_than_jacobi_on_a_sheared_packing():
    spec = SimulationSpec(n=1200, alpha=3.0, dissipation="contact", preconditioner="gauss-seidel")
    radii, positions, box_length = reference.packing(n=1200, alpha=3.0)
    runs = {}
    for name in ("gauss-seidel", "jacobi"):
        integ = Integrator(spec.replace(preconditioner=name), radii, box_length)
        state = State.at_rest(positions)
        integ.advance(state, 200)
        integ.advance(state, 100)
        runs[name] = integ.solver_iterations
    assert 0 < runs["gauss-seidel"] < 0.8 * runs["jacobi"]
