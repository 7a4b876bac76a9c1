import hypothesis.extra.numpy as hnp
import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import given

import reference
from polyshear import box, dynamics, motion
from polyshear.dynamics import Integrator, State, UnstableError
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec

SMALL = dict(n=250, alpha=3.0)


def small_state(**changes):
    spec = SimulationSpec(**{**SMALL, **changes})
    radii, positions, box_length = reference.packing(**SMALL)
    return spec, Integrator(spec, radii, box_length), State.at_rest(positions)


@pytest.mark.parametrize("fraction", [0.0, 0.13, 0.38, 0.5, 0.71, 0.96])
@pytest.mark.parametrize("law", ["durian", "harmonic"])
def test_contact_solve_agrees_with_dense_direct_solve(fraction, law):
    spec, integ, state = small_state(dissipation="contact", contact_law=law, solver_tolerance=1e-12, strain_rate=1e-3)
    state.step = round(fraction / spec.strain_per_step)
    shift = box.offset(dynamics.strain(spec, state), integ.box_length)
    w, iterations = integ.nonaffine_velocity(state)
    assert iterations > 0
    v = reference.contact_velocities(state.positions, integ.radii, integ.box_length, shift, spec.strain_rate,
                                     spec.background_drag, law)
    affine = np.zeros_like(v)
    affine[:, 0] = spec.strain_rate * state.positions[:, 1]
    np.testing.assert_allclose(w + affine, v, rtol=0, atol=1e-9 * np.abs(v).max())


@pytest.mark.parametrize("tolerance", [1e-3, 1e-6, 1e-9])
def test_contact_solve_meets_its_tolerance(tolerance):
    spec, integ, state = small_state(dissipation="contact", solver_tolerance=tolerance)
    state.step = round(0.3 / spec.strain_per_step)
    shift = box.offset(dynamics.strain(spec, state), integ.box_length)
    w, _ = integ.nonaffine_velocity(state)
    a, rhs, affine = reference.contact_system(state.positions, integ.radii, integ.box_length, shift,
                                              spec.strain_rate, spec.background_drag)
    residual = np.linalg.norm(a @ (w + affine) - rhs)
    assert residual <= tolerance * np.linalg.norm(rhs - a @ affine) * (1 + 1e-9)


def test_mean_field_velocity_is_the_force():
    spec, integ, state = small_state(dissipation="mean-field")
    before = integ.forces(state)
    w, iterations = integ.nonaffine_velocity(state)
    integ.advance(state, 1)
    np.testing.assert_array_equal(state.nonaffine_velocity, w)  # the step uses what nonaffine_velocity gives
    assert iterations == 0
    np.testing.assert_allclose(state.nonaffine_velocity, before, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("dissipation", ["mean-field", "contact"])
def test_disks_without_contacts_follow_the_affine_flow_exactly(dissipation):
    n = 64
    spec = SimulationSpec(n=n, alpha=1.0, dissipation=dissipation, strain_rate=1e-2)
    box_length = 40.0
    grid = (np.arange(8) + 0.5) * 5.0
    positions = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    integ = Integrator(spec, np.full(n, 1.0), box_length)
    state = State.at_rest(positions)
    integ.advance(state, 700)  # 700 steps of dt 0.1 at rate 1e-2: strain 0.7, s·L = 28
    g = dynamics.strain(spec, state)
    moved = box.unwrap(state.positions, state.images, box_length, box.offset(g, box_length)) - positions
    np.testing.assert_allclose(moved[:, 0], g * positions[:, 1], atol=1e-9)
    np.testing.assert_allclose(moved[:, 1], 0.0, atol=1e-12)
    assert np.all(state.nonaffine_velocity == 0.0)


@pytest.mark.parametrize("dissipation", ["mean-field", "contact"])
def test_split_whole_and_restored_runs_give_the_same_bits(dissipation):
    spec = SimulationSpec(**SMALL, dissipation=dissipation, strain_rate=2e-3)
    radii, positions, box_length = reference.packing(**SMALL)
    whole_integ = Integrator(spec, radii, box_length, skin=0.1)
    whole = State.at_rest(positions)
    whole_integ.advance(whole, 400)
    assert whole_integ.rebuilds > 2  # the list was rebuilt inside the run

    split = State.at_rest(positions)
    integ = Integrator(spec, radii, box_length, skin=0.1)
    integ.advance(split, 150)
    saved = split.copy()
    integ.advance(split, 101)
    integ.advance(split, 149)

    restored = saved.copy()
    Integrator(spec, radii, box_length).advance(restored, 250)  # a fresh integrator, another skin

    for other in (split, restored):
        assert other.step == whole.step == 400
        np.testing.assert_array_equal(other.positions, whole.positions)
        np.testing.assert_array_equal(other.images, whole.images)
        np.testing.assert_array_equal(other.nonaffine_velocity, whole.nonaffine_velocity)


@pytest.mark.parametrize("dissipation", ["mean-field", "contact"])
def test_observing_in_the_advance_call_gives_the_bits_of_observe_and_of_a_fresh_integrator(dissipation):
    """advance(observe=True) (the kept pair list, one kernel call) against advance then
    observe, and against a fresh integrator that builds its own list at that state."""
    spec = SimulationSpec(**SMALL, dissipation=dissipation, strain_rate=2e-3)
    radii, positions, box_length = reference.packing(**SMALL)
    together, apart = State.at_rest(positions), State.at_rest(positions)
    integ, other = Integrator(spec, radii, box_length, skin=0.1), Integrator(spec, radii, box_length, skin=0.1)
    for n in (0, 37, 120, 1, 90):
        seen = integ.advance(together, n, observe=True)
        other.advance(apart, n)
        for expected in (other.observe(apart), Integrator(spec, radii, box_length).observe(apart.copy())):
            assert seen == expected  # every field, bit for bit
        np.testing.assert_array_equal(together.positions, apart.positions)
        np.testing.assert_array_equal(together.nonaffine_velocity, apart.nonaffine_velocity)
    assert integ.rebuilds >= 0 and integ.advance(together, 5) is None


def test_same_spec_same_bits_from_packing_to_sheared_state():
    spec = SimulationSpec(n=300, alpha=10.0, dissipation="contact", seed=4)
    from polyshear import packing
    states = []
    for _ in range(2):
        radii, positions, box_length = packing.jammed_packing(spec)
        state = State.at_rest(positions)
        Integrator(spec, radii, box_length).advance(state, 200)
        states.append(state)
    np.testing.assert_array_equal(states[0].positions, states[1].positions)
    np.testing.assert_array_equal(states[0].nonaffine_velocity, states[1].nonaffine_velocity)


@pytest.mark.parametrize("dissipation", ["mean-field", "contact"])
def test_strain_ten_thousand_keeps_positions_in_the_box_and_images_exact(dissipation):
    spec = SimulationSpec(**SMALL, dissipation=dissipation, dt=0.1)
    radii, positions, box_length = reference.packing(**SMALL)
    rng = np.random.default_rng(0)
    images = rng.integers(-3, 4, size=(len(radii), 2))
    per_unit = round(1.0 / spec.strain_per_step)
    runs = {}
    for whole_strains in (1, 10_000):
        start = whole_strains * per_unit - 300  # crosses an integer strain in the run
        state = State(positions.copy(), images.copy(), np.zeros_like(positions), start)
        Integrator(spec, radii, box_length).advance(state, 600)
        assert np.all((state.positions >= 0) & (state.positions < box_length))
        s0 = box.offset(start * spec.strain_per_step, box_length)
        s1 = box.offset(dynamics.strain(spec, state), box_length)
        moved = box.unwrap(state.positions, state.images, box_length, s1) - box.unwrap(positions, images, box_length, s0)
        runs[whole_strains] = (state, moved)
    (a, da), (b, db) = runs[1], runs[10_000]
    np.testing.assert_array_equal(a.images, b.images)
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-7)
    np.testing.assert_allclose(da, db, atol=1e-7)
    # the unwrapped displacement is the affine one (a missed n_x += n_y would add n_y·L) (γ̇ t y_unwrapped) plus a small nonaffine part
    y_unwrapped = positions[:, 1] + images[:, 1] * box_length
    affine = 600 * spec.strain_per_step * y_unwrapped
    assert np.abs(da[:, 0] - affine).max() < 0.05


@pytest.mark.parametrize("dissipation", ["mean-field", "contact"])
def test_a_step_past_the_stability_limit_raises_naming_dt(dissipation):
    spec, integ, state = small_state(dissipation=dissipation, dt=8.0)
    with pytest.raises(UnstableError, match=r"dt=8") as err:
        integ.advance(state, 2000)
    assert isinstance(err.value, InputError)
    assert "\n" not in str(err.value)
    assert np.all(np.isfinite(state.positions)) and np.all(np.isfinite(state.nonaffine_velocity))
    assert 0 <= state.step < 2000


@pytest.mark.parametrize("alpha,n", [(10.0, 400), (20.0, 700)])
@pytest.mark.parametrize("dissipation", ["mean-field", "contact"])
def test_wide_size_ratios_shear_without_blow_up(alpha, n, dissipation):
    spec = SimulationSpec(n=n, alpha=alpha, dissipation=dissipation, strain_rate=1e-3)
    radii, positions, box_length = reference.packing(n=n, alpha=alpha)
    integ = Integrator(spec, radii, box_length)
    state = State.at_rest(positions)
    e0 = integ.potential_energy(state)
    integ.advance(state, 1000)  # strain 0.1
    e1 = integ.potential_energy(state)
    assert np.all(np.isfinite(state.positions)) and np.all((state.positions >= 0) & (state.positions < box_length))
    assert 0 < e1 < 10 * e0 + 1e-3
    assert integ.shear_stress(state) > 0  # sheared packings resist


def test_bad_state_and_steps_are_refused():
    spec, integ, state = small_state()
    with pytest.raises(InputError, match="n_steps"):
        integ.advance(state, -1)
    bad = state.copy()
    bad.images = bad.images.astype(np.int32)
    with pytest.raises(InputError, match="images"):
        integ.advance(bad, 1)
    with pytest.raises(InputError, match="radii"):
        Integrator(spec, np.ones(3), 30.0)


TWO_LEVEL = dict(n=1200, alpha=3.0)  # a box of >= 8 blocks per side (two_level.MIN_GRID)


def two_level_state(**changes):
    spec = SimulationSpec(**{**TWO_LEVEL, "preconditioner": "two-level", **changes})
    radii, positions, box_length = reference.packing(**TWO_LEVEL)
    return spec, Integrator(spec, radii, box_length), State.at_rest(positions)


@pytest.mark.parametrize("fraction", [0.13, 0.96])
def test_two_level_solve_agrees_with_dense_direct_solve_and_beats_jacobi(fraction):
    spec, integ, state = two_level_state(dissipation="contact", solver_tolerance=1e-12, strain_rate=1e-3)
    state.step = round(fraction / spec.strain_per_step)
    shift = box.offset(dynamics.strain(spec, state), integ.box_length)
    w, iterations = integ.nonaffine_velocity(state)
    jacobi = spec.replace(preconditioner="jacobi")
    _, jacobi_iterations = Integrator(jacobi, integ.radii, integ.box_length).nonaffine_velocity(state)
    assert 0 < iterations < jacobi_iterations  # the coarse correction was used and pays
    v = reference.contact_velocities(state.positions, integ.radii, integ.box_length, shift, spec.strain_rate,
                                     spec.background_drag)
    affine = np.zeros_like(v)
    affine[:, 0] = spec.strain_rate * state.positions[:, 1]
    np.testing.assert_allclose(w + affine, v, rtol=0, atol=1e-9 * np.abs(v).max())


@pytest.mark.parametrize("tolerance", [1e-3, 1e-6])
def test_two_level_solve_meets_its_tolerance(tolerance):
    spec, integ, state = two_level_state(dissipation="contact", solver_tolerance=tolerance)
    state.step = round(0.3 / spec.strain_per_step)
    shift = box.offset(dynamics.strain(spec, state), integ.box_length)
    w, _ = integ.nonaffine_velocity(state)
    a, rhs, affine = reference.contact_system(state.positions, integ.radii, integ.box_length, shift,
                                              spec.strain_rate, spec.background_drag)
    assert np.linalg.norm(a @ (w + affine) - rhs) <= tolerance * np.linalg.norm(rhs - a @ affine) * (1 + 1e-9)


def test_two_level_split_and_restored_runs_give_the_same_bits():
    spec = SimulationSpec(**TWO_LEVEL, dissipation="contact", strain_rate=2e-3, preconditioner="two-level")
    radii, positions, box_length = reference.packing(**TWO_LEVEL)
    whole_integ = Integrator(spec, radii, box_length, skin=0.1)
    whole = State.at_rest(positions)
    whole_integ.advance(whole, 200)
    assert whole_integ.rebuilds > 2
    split = State.at_rest(positions)
    integ = Integrator(spec, radii, box_length, skin=0.1)
    integ.advance(split, 70)
    restored = split.copy()
    integ.advance(split, 130)
    Integrator(spec, radii, box_length).advance(restored, 130)
    for other in (split, restored):
        np.testing.assert_array_equal(other.positions, whole.positions)
        np.testing.assert_array_equal(other.nonaffine_velocity, whole.nonaffine_velocity)


def test_unknown_preconditioner_is_refused():
    with pytest.raises(InputError, match="preconditioner"):
        SimulationSpec(**SMALL, preconditioner="multigrid")


@given(hnp.arrays(np.float64, st.integers(1, 300), elements=st.floats(0.0, 1e300, allow_subnormal=True)))
def test_largest_square_read_as_integers_is_the_float_maximum(squares):
    # the rebuild bound reads non-negative doubles as int64 bit patterns
    assert motion.largest(squares, np.empty(1, dtype=np.int64)) == squares.max()


def test_move_check_refuses_a_step_and_leaves_the_positions():
    xy = np.array([[1.0, 2.0, 3.0], [1.0, 1.0, 1.0]])
    before = xy.copy()
    xy_next, squares = np.empty_like(xy), np.empty(3)
    for w, status in (([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]], 1), ([[0.0, 0.0], [0.0, 3.0], [0.0, 0.0]], 2)):
        outside, got = motion.move_checked(xy, xy_next, np.array(w), 0.1, 1e-4, 10.0, 4.0, squares)
        assert got == status and not outside
        np.testing.assert_array_equal(xy, before)
    outside, got = motion.move_checked(xy, xy_next, np.array([[0.0, -1.0], [0.0, 0.0], [0.0, 0.0]]), 20.0, 0.0,
                                          10.0, 4.0, squares)
    assert got == 0 and outside and xy_next[1, 0] == -19.0
    np.testing.assert_array_equal(squares, [1.0, 0.0, 0.0])


def test_velocities_is_a_read_write_alias_of_the_nonaffine_velocity():
    _, _, state = small_state()
    assert state.velocities is state.nonaffine_velocity
    replacement = np.ones_like(state.nonaffine_velocity)
    state.velocities = replacement
    assert state.nonaffine_velocity is replacement
    assert state.copy().velocities is not replacement and np.all(state.copy().velocities == 1.0)
