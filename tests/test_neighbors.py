import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import box, neighbors, sizes
from polyshear.errors import InputError
import reference


def pair_set(row_start, partners):
    rows = np.repeat(np.arange(len(row_start) - 1), np.diff(row_start))
    return set(zip(rows.tolist(), partners.tolist()))


def random_disks(n, alpha, phi, seed):
    rng = np.random.default_rng(seed)
    radii = sizes.sample(n, "exponential", alpha, rng)
    box_length = float(np.sqrt(np.pi * np.sum(radii**2) / phi))
    return radii, rng.random((n, 2)) * box_length, box_length


@pytest.mark.parametrize("fraction", np.linspace(0.0, 1.0, 13)[:-1].tolist() + [0.4999, 0.9999])
def test_list_equals_brute_force_at_offsets_over_the_period(fraction):
    radii, positions, box_length = random_disks(400, 10.0, 0.9, seed=3)
    shift = fraction * box_length
    got = pair_set(*neighbors.build(positions, radii, box_length, shift, skin=0.4))
    assert got == reference.pairs_within(positions, radii, box_length, shift, 0.4)


@given(seed=st.integers(0, 10_000), fraction=st.floats(0, 1, exclude_max=True), skin=st.floats(0.05, 1.0),
       alpha=st.sampled_from([1.0, 3.0, 10.0]))
def test_list_equals_brute_force_property(seed, fraction, skin, alpha):
    radii, positions, box_length = random_disks(300, alpha, 0.9, seed)
    shift = fraction * box_length
    row_start, partners = neighbors.build(positions, radii, box_length, shift, skin=skin)
    assert pair_set(row_start, partners) == reference.pairs_within(positions, radii, box_length, shift, skin)
    # rows sorted and strictly above the diagonal
    rows = np.repeat(np.arange(len(radii)), np.diff(row_start))
    assert np.all(partners > rows)
    assert all(np.all(np.diff(partners[a:b]) > 0) for a, b in zip(row_start[:-1], row_start[1:]))


def test_small_box_scans_everything_and_stays_correct():
    # box barely larger than the check: the windows wrap onto themselves
    radii, positions, box_length = random_disks(60, 2.0, 0.9, seed=1)
    for shift in (0.0, 0.3 * box_length, 0.77 * box_length):
        got = pair_set(*neighbors.build(positions, radii, box_length, shift, skin=0.5))
        assert got == reference.pairs_within(positions, radii, box_length, shift, 0.5)


def test_box_too_small_for_the_cutoff_is_refused():
    radii, positions, box_length = random_disks(40, 10.0, 0.93, seed=0)
    with pytest.raises(InputError, match="too small"):
        neighbors.build(positions, radii, box_length, 0.0)


def test_list_is_the_same_for_strain_and_strain_plus_one():
    radii, positions, box_length = random_disks(300, 10.0, 0.9, seed=5)
    a = neighbors.build(positions, radii, box_length, box.offset(0.37, box_length))
    b = neighbors.build(positions, radii, box_length, box.offset(1.37, box_length))
    assert pair_set(*a) == pair_set(*b)


@st.composite
def cell_assignments(draw):
    """(cell of every particle, number of cells): empty cells, crowded cells, one cell."""
    n_cells = draw(st.integers(1, 40))
    cells = draw(st.lists(st.integers(0, n_cells - 1), min_size=0, max_size=200))
    return np.array(cells, dtype=draw(st.sampled_from([np.int32, np.int64]))), n_cells


@given(cell_assignments(), st.integers(0, 8))
def test_counting_sort_is_a_stable_sort_by_cell(assignment, padding):
    cell_of, n_cells = assignment
    order = np.full(cell_of.size + padding, 7, dtype=np.uint32)
    start = neighbors.counting_sort(cell_of, n_cells, order)
    assert np.array_equal(order[:cell_of.size], np.argsort(cell_of, kind="stable"))
    assert np.all(order[cell_of.size:] == 7)  # the padding is left alone
    assert np.array_equal(start, np.concatenate([[0], np.cumsum(np.bincount(cell_of, minlength=n_cells))]))
