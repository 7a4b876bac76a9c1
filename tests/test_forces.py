import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import reference
from polyshear import box, forces, neighbors, sizes
from polyshear.errors import InputError


def overlapping_disks(n, alpha, phi, seed):
    """Random (unrelaxed) placement: many overlaps of all sizes."""
    rng = np.random.default_rng(seed)
    radii = sizes.sample(n, "exponential", alpha, rng)
    box_length = float(np.sqrt(np.pi * np.sum(radii**2) / phi))
    return radii, rng.random((n, 2)) * box_length, box_length


laws = st.sampled_from(["durian", "harmonic"])


@pytest.mark.parametrize("fraction", np.linspace(0.0, 1.0, 9)[:-1].tolist() + [0.999])
@pytest.mark.parametrize("law", ["durian", "harmonic"])
def test_forces_energy_stress_equal_brute_force_alpha_10(fraction, law):
    radii, positions, box_length = overlapping_disks(350, 10.0, 0.93, seed=11)
    shift = fraction * box_length
    got = forces.system_forces(positions, radii, box_length, shift, law)
    want = reference.forces_energy_stress(positions, radii, box_length, shift, law)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-10, atol=1e-12)
    assert got[1] == pytest.approx(want[1], rel=1e-12)
    assert got[2] == pytest.approx(want[2], rel=1e-10, abs=1e-14)


@given(seed=st.integers(0, 10_000), fraction=st.floats(0, 1, exclude_max=True), law=laws)
def test_forces_sum_to_zero(seed, fraction, law):
    radii, positions, box_length = overlapping_disks(250, 10.0, 0.93, seed)
    f, _, _ = forces.system_forces(positions, radii, box_length, fraction * box_length, law)
    assert np.abs(f).max() > 0.01  # there are forces to cancel
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-11)


@given(seed=st.integers(0, 10_000), fraction=st.floats(0, 1, exclude_max=True))
def test_permutation_equivariance(seed, fraction):
    radii, positions, box_length = overlapping_disks(250, 10.0, 0.93, seed)
    shift = fraction * box_length
    perm = np.random.default_rng(seed + 1).permutation(len(radii))
    f, e, s = forces.system_forces(positions, radii, box_length, shift)
    fp, ep, sp = forces.system_forces(positions[perm], radii[perm], box_length, shift)
    np.testing.assert_allclose(fp, f[perm], rtol=1e-12, atol=1e-13)
    assert ep == pytest.approx(e, rel=1e-12)
    assert sp == pytest.approx(s, rel=1e-10, abs=1e-15)


@given(seed=st.integers(0, 10_000), fraction=st.floats(0, 1, exclude_max=True),
       tx=st.floats(-50, 50), ty=st.floats(-50, 50), nx=st.integers(-2, 2), ny=st.integers(-2, 2))
def test_translation_and_lees_edwards_image_invariance(seed, fraction, tx, ty, nx, ny):
    radii, positions, box_length = overlapping_disks(250, 10.0, 0.93, seed)
    shift = fraction * box_length
    f, e, s = forces.system_forces(positions, radii, box_length, shift)
    # a rigid translation of everything, then one particle moved by a Lees–Edwards image vector
    moved = positions + np.array([tx, ty])
    moved[7] += [nx * box_length + ny * shift, ny * box_length]
    images = np.zeros(moved.shape, dtype=np.int64)
    box.wrap(moved, images, box_length, shift)
    ft, et, st_ = forces.system_forces(moved, radii, box_length, shift)
    np.testing.assert_allclose(ft, f, rtol=1e-8, atol=1e-10)
    assert et == pytest.approx(e, rel=1e-8)
    assert st_ == pytest.approx(s, rel=1e-6, abs=1e-12)


@given(strain=st.floats(0, 1e4), seed=st.integers(0, 100))
def test_strain_and_strain_plus_one_give_the_same_forces(strain, seed):
    radii, positions, box_length = overlapping_disks(250, 10.0, 0.93, seed)
    a = forces.system_forces(positions, radii, box_length, box.offset(strain, box_length))
    b = forces.system_forces(positions, radii, box_length, box.offset(strain + 1.0, box_length))
    np.testing.assert_allclose(a[0], b[0], rtol=1e-6, atol=1e-8)


def test_pair_law_magnitudes():
    # two disks R = 1 and 2 at distance 2.5: overlap 0.5, σ = 3
    radii = np.array([1.0, 2.0] + [0.5] * 40)
    positions = np.array([[10.0, 10.0], [12.5, 10.0]] + [[30.0 + (k % 8) * 1.5, 5.0 + (k // 8) * 6.0] for k in range(40)])
    for law, magnitude in (("durian", 0.5 / 3.0), ("harmonic", 0.5)):
        f, e, _ = forces.system_forces(positions, radii, 60.0, 0.0, law)
        np.testing.assert_allclose(f[0], [-magnitude, 0.0], rtol=1e-14)
        np.testing.assert_allclose(f[1], [magnitude, 0.0], rtol=1e-14)
        assert e * len(radii) == pytest.approx(0.5 * 0.5 * magnitude, rel=1e-14)


def test_unknown_law_is_refused():
    with pytest.raises(InputError, match="hooke"):
        forces.law_code("hooke")


def test_stress_is_positive_when_compressive_diagonal_contacts_dominate():
    # a contact along the compressive direction (-1, 1) gives σ_xy > 0
    radii = np.array([1.0, 1.0] + [0.5] * 40)
    a = np.array([20.0, 20.0])
    positions = np.array([a, a + np.array([-1.0, 1.0]) * 1.8 / np.sqrt(2)]
                         + [[40.0 + (k % 8) * 1.5, 5.0 + (k // 8) * 6.0] for k in range(40)])
    _, _, s = forces.system_forces(positions, radii, 60.0, 0.0)
    assert s > 0


@pytest.mark.parametrize("fraction", [0.0, 0.21, 0.5, 0.77, 0.999])
@pytest.mark.parametrize("law", ["durian", "harmonic"])
def test_step_kernel_forces_equal_brute_force_alpha_10(fraction, law):
    # the blocked kernel that the step loop uses, with a block smaller than the list
    radii, positions, box_length = overlapping_disks(350, 10.0, 0.93, seed=12)
    shift = fraction * box_length
    row_start, partners = neighbors.build(positions, radii, box_length, shift)
    first = neighbors.row_of_pairs(row_start)
    got = np.empty_like(positions)
    forces.list_forces(positions[:, 0].copy(), positions[:, 1].copy(), radii, box_length, shift, first, partners,
                       forces.law_code(law), got, np.empty((5, 64)))
    want, _, _ = reference.forces_energy_stress(positions, radii, box_length, shift, law)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


@st.composite
def overlapping_placements(draw):
    """Disks of radii in [1, α] placed uniformly at area fraction φ (many overlaps), a shift and a law."""
    n = draw(st.integers(2, 60))
    alpha = draw(st.sampled_from([1.0, 3.0, 10.0]))
    radii = np.array(draw(st.lists(st.floats(1.0, alpha), min_size=n, max_size=n)))
    phi = draw(st.sampled_from([0.5, 0.93, 1.2]))
    box_length = max(float(np.sqrt(np.pi * np.sum(radii**2) / phi)), 4.0 * (alpha + neighbors.DEFAULT_SKIN) + 1.0)
    unit = st.floats(0.0, 1.0, exclude_max=True)
    positions = np.array(draw(st.lists(st.tuples(unit, unit), min_size=n, max_size=n))) * box_length
    shift = draw(unit) * box_length
    return radii, positions % box_length, box_length, shift, draw(laws)


@given(overlapping_placements())
def test_the_observing_pass_has_the_bits_of_list_forces_and_system_forces(placement):
    radii, positions, box_length, shift, law = placement
    row_start, partners = neighbors.build(positions, radii, box_length, shift)
    first = neighbors.row_of_pairs(row_start)
    x, y, code = positions[:, 0].copy(), positions[:, 1].copy(), forces.law_code(law)
    w, w_observed, f = np.empty_like(positions), np.empty_like(positions), np.empty_like(positions)
    deep = forces.list_forces(x, y, radii, box_length, shift, first, partners, code, w, np.empty((5, 16)))
    _, energy, virial, _ = forces.system_forces_jit(positions, radii, box_length, shift, row_start, partners, code, f)
    got = forces.list_forces_observed(x, y, radii, box_length, shift, first, partners, code, w_observed,
                                      np.empty((7, 16)))
    same_bits = lambda a, b: np.float64(a).tobytes() == np.float64(b).tobytes() or np.isnan(a) and np.isnan(b)  # noqa: E731
    assert got[0] == deep and same_bits(got[1], energy) and same_bits(got[2], virial)  # coincident disks: NaN
    np.testing.assert_array_equal(w_observed, w)
