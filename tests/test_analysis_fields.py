import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from polyshear.analysis import binning, fields
from polyshear.errors import InputError
from polyshear.box import minimum_image_array

L = 20.0
GRID = fields.FieldGrid(r_max=9.0, n_r=6, n_theta=12, xy_extent=6.0, n_xy=8)


def _frame(seed, n):
    rng = np.random.default_rng(seed)
    return rng.random((n, 2)) * L, rng.normal(size=(n, 2)), 0.5 + 2 * rng.random(n)


@given(seed=st.integers(0, 10_000), n=st.integers(2, 60), shift=st.floats(0, L, exclude_max=True),
       relative=st.booleans(), n_theta=st.sampled_from([12, 7, 1]), polar=st.booleans())
def test_numba_binning_equals_the_numpy_reference(seed, n, shift, relative, n_theta, polar):
    # odd n_theta takes the kernel's other path for the reverse direction of a pair
    pos, disp, radius = _frame(seed, n)
    grid = fields.FieldGrid(r_max=9.0, n_r=6, n_theta=n_theta, xy_extent=6.0, n_xy=8, polar=polar)
    classes = fields.reference_classes(radius, [(radius.min(), np.median(radius))], [0.5, 1.2, 2.5])
    fast = fields.bin_pairs(pos, disp, L, [shift], classes, grid, relative)
    slow = fields.bin_pairs_reference(pos, disp, L, shift, classes, grid, relative)
    for key in fast:
        np.testing.assert_array_equal(fast[key][..., 0], slow[key][..., 0])  # counts exactly
        np.testing.assert_allclose(fast[key], slow[key], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("relative, n_theta", [(False, 12), (True, 7)])
def test_a_dense_frame_that_overflows_the_kernels_buffer_equals_the_reference(relative, n_theta):
    # ~2700 neighbours per disk within r_max: the first disks in cell order have more
    # candidates than the kernel's buffer holds, so they are binned in several flushes;
    # and of ~5e6 pairs some hundreds take the exact angle test
    pos, disp, radius = _frame(7, 3500)
    grid = fields.FieldGrid(r_max=L / 2, n_r=6, n_theta=n_theta, xy_extent=6.0, n_xy=8)
    # the first disk in cell order has every neighbour after it: all are its candidates
    fewest = min(np.sum(np.hypot(*minimum_image_array(pos - p, L, 3.7).T) < grid.r_max) - 1 for p in pos)
    assert fewest > binning.BUFFER
    classes = fields.reference_classes(radius, [(0.5, 1.0), (0.8, 2.0)], [0.5, 1.2, 2.5])
    fast = fields.bin_pairs(pos, disp, L, [3.7], classes, grid, relative)
    slow = fields.bin_pairs_reference(pos, disp, L, 3.7, classes, grid, relative)
    for key in fast:
        np.testing.assert_array_equal(fast[key][..., 0], slow[key][..., 0])
        np.testing.assert_allclose(fast[key], slow[key], rtol=1e-9, atol=1e-12)


@st.composite
def wrapped_frames(draw, max_disks=60):
    """Positions in [0, L)², displacements and radii of 2 to ``max_disks`` disks.

    Each disk k is moved off the drawn point by a fixed sub-1e-3 offset of its own (golden-
    ratio steps), so that the simple values Hypothesis favours (0, 1, ...) do not put pairs
    exactly on bin edges, where kernel and reference may break the tie differently.
    """
    n = draw(st.integers(2, max_disks))
    coordinate = st.floats(0.0, L, exclude_max=True, allow_nan=False)
    pos = np.array(draw(st.lists(st.tuples(coordinate, coordinate), min_size=n, max_size=n)))
    k = np.arange(1, n + 1)
    pos = (pos + 1e-3 * np.column_stack([(k * 0.6180339887498949) % 1, (k * 0.4142135623730951) % 1])) % L
    disp = np.array(draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=n, max_size=n)))
    radius = np.array(draw(st.lists(st.floats(0.5, 2.5), min_size=n, max_size=n)))
    return pos, disp, radius


def _clear_of_bin_edges(pos, shift, grid, gap=1e-9):
    """True unless a pair's separation lies within ``gap`` of a bin edge (r, θ, x or y), where
    the kernel and the reference may round to different sides (ties, not a difference).
    The r edges include 0 and r_max."""

    def near(x, width):
        return np.any(np.abs(x / width - np.round(x / width)) * width < gap)

    for i in range(len(pos)):
        d = minimum_image_array(np.delete(pos, i, axis=0) - pos[i], L, shift)
        r = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(d[:, 1], d[:, 0])
        if (near(r, grid.r_max / grid.n_r) or near(theta, 2 * np.pi / grid.n_theta)
                or near(d, 2 * grid.xy_extent / grid.n_xy)):
            return False
    return True


@given(frame=wrapped_frames(), shift=st.floats(0, L, exclude_max=True), r_max=st.floats(8.5, L / 2))
def test_a_reach_up_to_half_the_box_equals_the_reference(frame, shift, r_max):
    # r_max = L/2 is analyze's default in a box under 80 <R>: a row's span of cells is then
    # wider than the box, and every pair near |dx| = r_max must still be found once
    pos, disp, radius = frame
    grid = fields.FieldGrid(r_max=r_max, n_r=5, n_theta=12, xy_extent=6.0, n_xy=8)
    assume(_clear_of_bin_edges(pos, shift, grid))
    classes = fields.reference_classes(radius, [(0.0, 3.0)], [0.5, 1.5, 2.5])
    fast = fields.bin_pairs(pos, disp, L, [shift], classes, grid)
    slow = fields.bin_pairs_reference(pos, disp, L, shift, classes, grid)
    for key in fast:
        np.testing.assert_array_equal(fast[key][..., 0], slow[key][..., 0])
        np.testing.assert_allclose(fast[key], slow[key], rtol=1e-9, atol=1e-12)


@given(seed=st.integers(0, 10_000), n=st.integers(2, 80), shift=st.floats(0, L, exclude_max=True))
def test_counts_sum_to_the_number_of_pairs_inside_r_max(seed, n, shift):
    pos, disp, radius = _frame(seed, n)
    everyone = fields.reference_classes(radius, [(0, 10)])
    sums = fields.bin_pairs(pos, disp, L, [shift], everyone, GRID)
    pairs = 0
    for i in range(n):
        d = minimum_image_array(pos - pos[i], L, shift)
        r = np.hypot(d[:, 0], d[:, 1])
        pairs += np.sum((r < GRID.r_max) & (r > 0))
    assert sums["polar"][..., 0].sum() == pairs


@given(seed=st.integers(0, 10_000), shift=st.floats(0, L, exclude_max=True))
def test_permuting_disks_changes_nothing(seed, shift):
    pos, disp, radius = _frame(seed, 40)
    perm = np.random.default_rng(seed + 1).permutation(40)
    edges = [0.5, 1.0, 2.5]
    a = fields.bin_pairs(pos, disp, L, [shift], fields.reference_classes(radius, [(0.5, 1.5)], edges), GRID)
    b = fields.bin_pairs(pos[perm], disp[perm], L, [shift],
                         fields.reference_classes(radius[perm], [(0.5, 1.5)], edges), GRID)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-10, atol=1e-12)


@given(seed=st.integers(0, 10_000), shift=st.floats(0, L, exclude_max=True), nx=st.integers(-2, 2))
def test_shifting_the_box_by_an_image_vector_changes_nothing(seed, shift, nx):
    # translating every disk by (a, b) and re-wrapping is a symmetry of the periodic system
    pos, disp, radius = _frame(seed, 30)
    classes = fields.reference_classes(radius, [], [0.5, 2.5])
    moved = pos + np.array([3.3 + nx * L, 0.0])
    moved[:, 0] %= L
    a = fields.bin_pairs(pos, disp, L, [shift], classes, GRID)
    b = fields.bin_pairs(moved, disp, L, [shift], classes, GRID)
    np.testing.assert_array_equal(a["polar"][..., 0], b["polar"][..., 0])
    np.testing.assert_allclose(a["polar"], b["polar"], rtol=1e-9, atol=1e-12)


def test_a_reference_range_with_no_disks_is_a_clear_error():
    with pytest.raises(InputError, match="3-4 holds no disks"):
        fields.reference_classes(np.array([1.0, 1.2]), [(3.0, 4.0)])


def test_an_empty_radius_bin_is_allowed_and_stays_empty():
    classes = fields.reference_classes(np.array([1.0, 1.2, 1.1]), [], [0.5, 0.9, 2.0])
    pos, disp = np.array([[5.0, 5.0], [6.0, 5.0], [5.0, 7.0]]), np.ones((3, 2))
    sums = fields.bin_pairs(pos, disp, L, [0.0], classes, GRID)
    assert sums["polar"][0].sum() == 0 and sums["polar"][1, ..., 0].sum() == 6


@pytest.mark.parametrize("grid, match", [
    (fields.FieldGrid(r_max=11.0), "half the box"),
    (fields.FieldGrid(r_max=5.0, xy_extent=6.0), "xy_extent"),
    (fields.FieldGrid(r_max=5.0, xy_extent=5.0, n_r=0), "n_r"),
    # the kernel's offsets into one class's grid are int32
    (fields.FieldGrid(r_max=5.0, xy_extent=5.0, n_r=2**31 // 3 // 360 + 1, n_theta=360), "n_r \\* n_theta"),
    (fields.FieldGrid(r_max=5.0, xy_extent=5.0, n_xy=26755), r"n_xy\*\*2"),
])
def test_bad_grids_are_refused(grid, match):
    pos, disp, radius = _frame(0, 5)
    with pytest.raises(InputError, match=match):
        fields.bin_pairs(pos, disp, L, [0.0], fields.reference_classes(radius, [(0, 9)]), grid)


@given(frame=wrapped_frames(), shift=st.floats(0, L, exclude_max=True), relative=st.booleans())
def test_a_class_that_repeats_another_is_binned_once_with_the_same_bits(frame, shift, relative):
    """Bidisperse: the named ranges (each size ±1 %) hold the disks of the two radius bins.
    Binned once and copied, every class has the bits it has when binned alone."""
    pos, disp, radius = frame
    radius = np.where(radius < 1.5, 1.0, 2.0)
    sizes = np.unique(radius)
    ranges = [(0.99 * s, 1.01 * s) for s in sizes]
    edges = [0.5, 1.5, 2.5]
    classes = fields.reference_classes(radius, ranges, edges)
    _, copies = fields.distinct_classes(classes)
    assert len(copies) == sizes.size  # every range repeats its bin (an empty bin repeats nothing)
    both = fields.bin_pairs(pos, disp, L, [shift], classes, GRID, relative)
    named = fields.bin_pairs(pos, disp, L, [shift], fields.reference_classes(radius, ranges), GRID, relative)
    bins = fields.bin_pairs(pos, disp, L, [shift], fields.reference_classes(radius, (), edges), GRID, relative)
    np.testing.assert_array_equal(both["xy"], named["xy"])
    np.testing.assert_array_equal(both["polar"][:sizes.size], named["polar"])
    np.testing.assert_array_equal(both["polar"][sizes.size:], bins["polar"])
    slow = fields.bin_pairs_reference(pos, disp, L, shift, classes, GRID, relative)
    np.testing.assert_allclose(both["polar"], slow["polar"], rtol=1e-9, atol=1e-12)


def test_distinct_classes_leaves_distinct_classes_alone():
    radius = np.array([0.6, 0.9, 1.4, 2.2])
    classes = fields.reference_classes(radius, [(0.5, 1.5)], [0.5, 1.2, 2.5])
    same, copies = fields.distinct_classes(classes)
    assert same is classes and copies == []
    # two empty bins repeat each other: the later one is copied (zeros either way)
    empty = fields.reference_classes(radius, [], [0.1, 0.2, 0.3, 2.5])
    assert fields.distinct_classes(empty)[1] == [(0, 1)]


@st.composite
def overlapping_ranges(draw, radius):
    """One to three named ranges [lo, hi] between drawn radii of the frame (so each holds a
    disk), free to overlap one another and the radius bins."""
    ends = st.sampled_from(np.sort(radius).tolist())
    out = []
    for _ in range(draw(st.integers(1, 3))):
        lo, hi = sorted((draw(ends), draw(ends)))
        out.append((lo, hi))
    return out


@given(frame=wrapped_frames(), data=st.data(), shift=st.floats(0, L, exclude_max=True), relative=st.booleans())
def test_overlapping_classes_have_the_bits_of_each_class_binned_alone(frame, data, shift, relative):
    """A disk in several classes gets its polar adds layer by layer (`fields.polar_layers`):
    every class keeps the adds, and the order, it has when binned alone."""
    pos, disp, radius = frame
    ranges = data.draw(overlapping_ranges(radius))
    edges = [0.0, 1.0, 1.7, 3.0]
    joint = fields.bin_pairs(pos, disp, L, [shift], fields.reference_classes(radius, ranges, edges), GRID, relative)
    for i, named in enumerate(ranges):
        alone = fields.bin_pairs(pos, disp, L, [shift], fields.reference_classes(radius, [named]), GRID, relative)
        np.testing.assert_array_equal(joint["polar"][i], alone["polar"][0])
        np.testing.assert_array_equal(joint["xy"][i], alone["xy"][0])
    bins = fields.bin_pairs(pos, disp, L, [shift], fields.reference_classes(radius, (), edges), GRID, relative)
    np.testing.assert_array_equal(joint["polar"][len(ranges):], bins["polar"])


@given(frame=wrapped_frames(), data=st.data())
def test_polar_layers_give_a_disk_one_class_per_layer_and_a_class_one_layer(frame, data):
    _, _, radius = frame
    classes = fields.reference_classes(radius, data.draw(overlapping_ranges(radius)), [0.0, 1.0, 1.7, 3.0])
    stride = 7
    layers = fields.polar_layers(classes, stride)
    assert layers.shape[1] == radius.size
    for c in range(classes.n_classes):
        members = np.flatnonzero([c in classes.class_idx[classes.class_ptr[i]:classes.class_ptr[i + 1]]
                                  for i in range(radius.size)])
        holding = np.flatnonzero((layers == c * stride).any(axis=1))
        if members.size:
            assert holding.size == 1  # one layer holds the class ...
            assert (np.flatnonzero(layers[holding[0]] == c * stride) == members).all()  # ... and all of it
        else:
            assert holding.size == 0
    # the radius bins share the first layer and give every binned disk its class there; the
    # named ranges come after them (docs/performance.md, "Layers: the radius bins first")
    binned = classes.class_ptr[1:] > classes.class_ptr[:-1]
    last = np.array([classes.class_idx[classes.class_ptr[i + 1] - 1] if binned[i] else -1 for i in range(radius.size)])
    in_bins = last >= classes.n_named
    np.testing.assert_array_equal(layers[0][in_bins], last[in_bins] * stride)
