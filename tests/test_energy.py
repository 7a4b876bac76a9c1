"""The energy balance dE/dt = P_in − D (polyshear.dissipation) and its recording."""

import numpy as np
import pytest
import reference

from polyshear import box, disk_dissipation, dynamics
from polyshear.dynamics import Integrator, State
from polyshear.errors import InputError
from polyshear.simulate import run_simulation
from polyshear.spec import SimulationSpec
from polyshear.trajectory import POWER_KEYS, open_trajectory

MODELS = ("contact", "mean-field")


def sheared_state(dissipation_model, **changes):
    spec = SimulationSpec(n=150, alpha=3.0, dissipation=dissipation_model, solver_tolerance=1e-10, seed=4, **changes)
    radii, positions, box_length = reference.packing(n=150, alpha=3.0, seed=4)
    integ = Integrator(spec, radii, box_length)
    state = State.at_rest(positions)
    integ.advance(state, 600)  # strain 0.024: contacts across the y boundary carry the jump
    return spec, integ, state


def reference_power(integ, spec, state):
    """(P_in, D, per-disk D) per disk from the dense direct solve of tests/reference.py."""
    r, L, rate = integ.radii, integ.box_length, spec.strain_rate
    shift = box.offset(dynamics.strain(spec, state), L)
    forces, _, stress = reference.forces_energy_stress(state.positions, r, L, shift)
    y = state.positions[:, 1]
    if spec.dissipation == "mean-field":
        w = forces
        disk = np.sum(w**2, axis=1)
        return rate * L**2 * stress / len(r), disk.sum() / len(r), disk
    v = reference.contact_velocities(state.positions, r, L, shift, rate, spec.background_drag)
    sep = reference.nearest_images(state.positions, L, shift)
    touching = (np.sqrt(np.sum(sep**2, axis=-1)) < r[:, None] + r[None, :]) & ~np.eye(len(r), dtype=bool)
    rows = np.rint((y[:, None] - sep[..., 1] - y[None, :]) / L)  # image row of the j touching i
    dv = v[:, None, :] - v[None, :, :]
    dv[..., 0] -= rows * rate * L  # the image of j moves faster by n γ̇L
    pair = np.where(touching, np.sum(dv**2, axis=-1), 0.0)
    drag = spec.background_drag * ((v[:, 0] - rate * y) ** 2 + v[:, 1] ** 2)
    disk = 0.5 * pair.sum(axis=1) + drag  # each pair appears twice in the dense matrix
    viscous = 0.5 * np.sum(np.where(touching, sep[..., 1] * dv[..., 0], 0.0)) / L**2
    assert pair.min() >= 0.0
    return rate * L**2 * (stress + viscous) / len(r), disk.sum() / len(r), disk


@pytest.mark.parametrize("model", MODELS)
def test_power_and_dissipation_agree_with_the_dense_reference(model):
    spec, integ, state = sheared_state(model)
    o = integ.observe(state)
    p_ref, d_ref, disk_ref = reference_power(integ, spec, state)
    np.testing.assert_allclose(o.input_power, p_ref, rtol=1e-7)
    np.testing.assert_allclose(o.dissipation_contact + o.dissipation_drag, d_ref, rtol=1e-7)
    disk = integ.disk_dissipation(state)
    assert disk.min() >= 0.0
    np.testing.assert_allclose(disk, disk_ref, rtol=1e-6, atol=1e-12 * disk_ref.max())
    # per-disk shares (half of each contact, plus own drag) sum to the total
    np.testing.assert_allclose(disk.sum(), len(disk) * (o.dissipation_contact + o.dissipation_drag), rtol=1e-12)
    if model == "contact":
        assert o.viscous_shear_stress > 0 and o.dissipation_contact > 10 * o.dissipation_drag
    else:
        assert o.viscous_shear_stress == 0 and o.dissipation_contact == 0


@pytest.mark.parametrize("model", MODELS)
def test_observe_leaves_the_trajectory_alone(model):
    _, integ, state = sheared_state(model)
    twin = state.copy()
    o = integ.observe(state)
    assert o.potential_energy == integ.potential_energy(state) and o.shear_stress == integ.shear_stress(state)
    integ.advance(state, 3)
    integ.advance(twin, 3)
    np.testing.assert_array_equal(state.positions, twin.positions)
    np.testing.assert_array_equal(state.nonaffine_velocity, twin.nonaffine_velocity)


@pytest.mark.parametrize("model", MODELS)
def test_one_step_obeys_the_balance(model):
    """(E_{n+1} − E_n)/dt = P_in − D of step n up to O(dt); without the jump it does not."""
    spec, integ, state = sheared_state(model)
    o, no_jump = integ.observe(state), integ.observe(state, jump=False)
    e0 = integ.potential_energy(state)
    integ.advance(state, 1)
    rate = (integ.potential_energy(state) - e0) / spec.dt_used
    balance = o.input_power - o.dissipation_contact - o.dissipation_drag
    assert abs(rate - balance) < 0.01 * o.input_power
    # the viscous contact forces carry a share of the stress the shear works against
    viscous_power = spec.strain_rate * integ.box_length**2 * o.viscous_shear_stress / spec.n
    if model == "contact":
        assert abs(rate - (balance - viscous_power)) > 0.02 * o.input_power
    if model == "contact":
        broken = no_jump.input_power - no_jump.dissipation_contact - no_jump.dissipation_drag
        assert abs(rate - broken) > 0.2 * o.input_power


def block_error(values, blocks=8):
    means = np.array([b.mean() for b in np.array_split(values, blocks)])
    return means.std(ddof=1) / np.sqrt(blocks)


@pytest.mark.parametrize("model", MODELS)
def test_steady_run_balances_within_errors_and_not_without_the_jump(model, tmp_path):
    spec = SimulationSpec(n=120, alpha=3.0, dissipation=model, strain=0.12, transient=0.04, record_every=0.0004,
                          solver_tolerance=1e-8, seed=2)
    with open_trajectory(run_simulation(spec, tmp_path / "t.nc", progress=False)) as ds:
        ds = ds.load()
        p, dc, dd = (ds[name].values for name in ("input_power", "dissipation_contact", "dissipation_drag"))
        e, t = ds.potential_energy.values, ds.time.values
        assert all(f"log_{name}" in ds for name in POWER_KEYS)
        integ = Integrator(spec, ds.radius.values, ds.attrs["box_length"])
        frames = range(0, ds.sizes["frame"] - 1, 6)
        states = (State(ds.position.values[f].copy(), ds.image.values[f].copy(), np.zeros((spec.n, 2)),
                        int(ds.step.values[f])) for f in frames)
        broken = np.array([o.input_power - o.dissipation_contact - o.dissipation_drag
                           for o in (integ.observe(s, jump=False) for s in states)])
    # frame k's rates against the energy change to frame k + 1 (forward Euler takes the left
    # value): the residuals average to ⟨P_in − D⟩ − ΔE/T exactly (the sum telescopes)
    observed = np.diff(e) / np.diff(t)
    residual = (p - dc - dd)[:-1] - observed
    error = block_error(residual)
    assert error < 0.02 * p.mean()  # the test has teeth: the balance's error is small against P_in
    assert abs(residual.mean()) < 3 * error
    np.testing.assert_allclose(residual.mean(), (p - dc - dd)[:-1].mean() - (e[-1] - e[0]) / (t[-1] - t[0]),
                               rtol=1e-6, atol=1e-9 * p.mean())
    if model == "contact":
        without = broken - observed[list(frames)]
        assert abs(without.mean()) > 10 * (error + block_error(without))


def test_disk_dissipation_post_pass_matches_the_recorded_totals(tmp_path):
    spec = SimulationSpec(n=120, alpha=5.0, strain=0.03, transient=0.01, record_every=0.005, solver_tolerance=1e-9,
                          seed=6)
    with open_trajectory(run_simulation(spec, tmp_path / "t.nc", progress=False)) as ds:
        ds = ds.load()
        per = disk_dissipation.frame_disk_dissipation(ds)
        total = ds.dissipation_contact.values + ds.dissipation_drag.values
        np.testing.assert_allclose(per.sum(axis=1) / spec.n, total, rtol=1e-6)
        _, mean, error, count = disk_dissipation.disk_dissipation_by_radius(ds.radius.values, per, bins=4)
    assert count.sum() == spec.n and np.all(np.isfinite(error[count > 0]))
    np.testing.assert_allclose(np.nansum(mean * count), per.mean(axis=0).sum(), rtol=1e-12)


def test_by_radius_refuses_bad_shapes():
    with pytest.raises(InputError, match="shape"):
        disk_dissipation.disk_dissipation_by_radius(np.ones(3), np.ones((2, 4)))
    with pytest.raises(InputError, match="2 frames"):
        disk_dissipation.disk_dissipation_by_radius(np.ones(3), np.ones((1, 3)))
