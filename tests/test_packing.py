import numpy as np
import pytest

import reference
from polyshear import forces, packing, sizes
from polyshear.dynamics import Integrator, State
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec


def test_same_seed_same_bits_other_seed_other_packing():
    spec = SimulationSpec(n=300, alpha=10.0, seed=7)
    a = packing.jammed_packing(spec)
    b = packing.jammed_packing(spec)
    c = packing.jammed_packing(spec.replace(seed=8))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_radii_are_the_seeded_sample_and_the_box_gives_phi():
    spec = SimulationSpec(n=300, alpha=10.0, seed=3, phi=0.9)
    radii, positions, box_length = packing.jammed_packing(spec)
    sample = sizes.sample(spec.n, spec.distribution, spec.alpha, np.random.default_rng(spec.seed))
    np.testing.assert_array_equal(np.sort(radii), np.sort(sample))
    assert np.pi * np.sum(radii**2) / box_length**2 == pytest.approx(0.9, rel=1e-12)
    assert np.all((positions >= 0) & (positions < box_length))


@pytest.mark.parametrize("law", ["durian", "harmonic"])
def test_relaxation_lowers_the_energy_to_force_balance(law):
    spec = SimulationSpec(n=300, alpha=10.0, contact_law=law)
    radii, start, box_length = packing.random_placement(spec)
    _, e_start, _ = forces.system_forces(start, radii, box_length, 0.0, law)
    relaxed = start.copy()
    iterations = packing.relax(relaxed, radii, box_length, law)
    assert iterations > 0
    f, e_end, _ = forces.system_forces(relaxed, radii, box_length, 0.0, law)
    assert e_end < 0.1 * e_start
    assert np.abs(f).max() < packing.FORCE_TOLERANCE
    # the reference agrees that this is force balance
    f_ref, _, _ = reference.forces_energy_stress(relaxed, radii, box_length, 0.0, law)
    assert np.abs(f_ref).max() < 2 * packing.FORCE_TOLERANCE


@pytest.mark.parametrize("phi", [0.86, 0.9, 0.95, 0.99])
def test_packings_from_phi_086_to_099_relax_and_shear(phi):
    spec = SimulationSpec(n=300, alpha=10.0, phi=phi, dissipation="mean-field", strain_rate=1e-3)
    radii, positions, box_length = packing.jammed_packing(spec)
    integ = Integrator(spec, radii, box_length)
    state = State.at_rest(positions)
    assert np.abs(integ.forces(state)).max() < packing.FORCE_TOLERANCE
    integ.advance(state, 500)
    assert np.all(np.isfinite(state.positions))
    assert integ.potential_energy(state) > 0


def test_alpha_20_packing_relaxes():
    radii, positions, box_length = reference.packing(n=700, alpha=20.0)
    assert 6.0 < radii.max() / radii.min() <= 20.0 * (1 + 1e-12)  # wider than the α = 10 range
    f, _, _ = forces.system_forces(positions, radii, box_length, 0.0)
    assert np.abs(f).max() < packing.FORCE_TOLERANCE


def test_too_few_disks_for_the_size_ratio_are_refused():
    with pytest.raises(InputError, match="too small"):
        packing.jammed_packing(SimulationSpec(n=40, alpha=10.0))
