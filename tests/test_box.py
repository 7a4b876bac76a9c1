"""Every form of the Lees–Edwards geometry (scalar, array, jitted, kernel helper) against
the plain scalar one, on named strategies: box sides, strains, separation vectors that
include exact half-box and image-shifted cases."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import box


@st.composite
def box_sides(draw):
    """A box side: round numbers (exact halves) or any length from 4 to 200."""
    return draw(st.one_of(st.sampled_from([4.0, 10.0, 17.0, 64.0, 100.0]),
                          st.floats(4.0, 200.0, allow_nan=False, allow_infinity=False)))


@st.composite
def strains(draw):
    """A total strain: whole numbers and their neighbours (s wraps there), or any in [0, 1e4]."""
    whole = draw(st.integers(0, 10_000))
    return draw(st.one_of(st.just(float(whole)), st.just(math.nextafter(float(whole), math.inf)),
                          st.just(max(0.0, math.nextafter(float(whole), -math.inf))),
                          st.floats(0.0, 1e4, allow_nan=False)))


@st.composite
def separations(draw, box_length, shift):
    """A separation (dx, dy): any, exactly half a box in x and/or y, or a short one moved by an image vector."""
    half = 0.5 * box_length
    kind = draw(st.sampled_from(["any", "half", "image"]))
    coord = st.floats(-3 * box_length, 4 * box_length, allow_nan=False)
    if kind == "any":
        return draw(coord), draw(coord)
    if kind == "half":
        return (draw(st.sampled_from([-half, half]) | coord),
                draw(st.sampled_from([-half, half, 0.0])))
    short = st.floats(-0.45 * box_length, 0.45 * box_length, allow_nan=False)
    nx, ny = draw(st.integers(-3, 3)), draw(st.integers(-3, 3))
    return draw(short) + nx * box_length + ny * shift, draw(short) + ny * box_length


@st.composite
def wrapped_differences(draw, box_length):
    """r_i − r_j of two positions wrapped into [0, L)² (what the kernels see), corners and edges included."""
    inside = st.floats(0.0, box_length, exclude_max=True, allow_nan=False) | st.sampled_from(
        [0.0, 0.5 * box_length, math.nextafter(box_length, 0.0)])
    return draw(inside) - draw(inside), draw(inside) - draw(inside)


@st.composite
def geometries(draw):
    """(L, γ, s, (dx, dy)) with s = offset(γ, L)."""
    box_length = draw(box_sides())
    strain = draw(strains())
    shift = box.offset(strain, box_length)
    return box_length, strain, shift, draw(separations(box_length, shift))


def is_nearest(d, box_length, shift, tol=1e-9):
    """No image of d shorter than L/2 is shorter than d (the y-first fold's guarantee: beyond
    L/2, which no contact or cutoff reaches, another row's image may be nearer)."""
    dx, dy = d
    r2 = dx * dx + dy * dy
    for ny in (-1, 0, 1):
        for nx in (-2, -1, 0, 1, 2):
            e2 = (dx + nx * box_length + ny * shift) ** 2 + (dy + ny * box_length) ** 2
            if e2 < r2 - tol * box_length**2 and e2 < (0.5 * box_length) ** 2:
                return False
    return True


def same_or_tie(got, ref, box_length):
    """The same bits, or a tie: both images have a component of exactly half a box (to
    rounding), so both are at least L/2 long, beyond every contact and cutoff."""
    if got == ref:
        return True
    edge = 0.5 * box_length * (1 - 1e-12)
    return max(abs(got[0]), abs(got[1])) >= edge and max(abs(ref[0]), abs(ref[1])) >= edge


@given(geometries())
def test_every_minimum_image_form_matches_the_scalar_one(geometry):
    box_length, _, shift, (dx, dy) = geometry
    ref = box.minimum_image(dx, dy, box_length, shift)
    assert abs(ref[0]) <= box_length / 2 and abs(ref[1]) <= box_length / 2
    assert is_nearest(ref, box_length, shift)
    assert box.minimum_image_jit(dx, dy, box_length, shift) == ref
    # array form, broadcasting a per-frame offset over a leading frame dimension
    d = np.array([[[dx, dy], [dy, dx]], [[dx, dy], [-dx, -dy]]])
    shifts = np.array([[shift], [box.offset(0.25, box_length)]])
    got = box.minimum_image_array(d, box_length, shifts)
    assert tuple(got[0, 0]) == ref
    for f in range(2):
        for m in range(2):
            assert tuple(got[f, m]) == box.minimum_image(*d[f, m], box_length, shifts[f, 0])


@given(box_sides(), strains(), st.data())
def test_the_kernel_form_for_wrapped_positions_matches_the_scalar_one(box_length, strain, data):
    shift = box.offset(strain, box_length)
    dx, dy = data.draw(wrapped_differences(box_length))
    ref = box.minimum_image(dx, dy, box_length, shift)
    for got in (box.minimum_image_wrapped(dx, dy, box_length, 0.5 * box_length, 1.0 / box_length, shift),
                box.minimum_image_wrapped_scalar(dx, dy, box_length, 0.5 * box_length, shift)):
        assert same_or_tie(got, ref, box_length)
        assert is_nearest(got, box_length, shift)


@given(geometries())
def test_strain_and_strain_plus_one_give_the_same_images(geometry):
    box_length, strain, shift, (dx, dy) = geometry
    later = box.offset(strain + 1.0, box_length)
    assert later == pytest.approx(shift, abs=1e-9 * box_length * max(1.0, strain)) or (
        abs(later - shift) == pytest.approx(box_length, abs=1e-9 * box_length * max(1.0, strain)))
    a = box.minimum_image(dx, dy, box_length, shift)
    b = box.minimum_image(dx, dy, box_length, later)
    if max(abs(a[0]), abs(a[1])) < 0.5 * box_length * (1 - 1e-6):  # not near a tie
        np.testing.assert_allclose(a, b, atol=1e-8 * box_length * max(1.0, strain))


@given(geometries(), st.integers(-3, 3), st.integers(-3, 3))
def test_minimum_image_is_invariant_under_image_vectors(geometry, nx, ny):
    box_length, _, shift, (dx, dy) = geometry
    a = box.minimum_image(dx, dy, box_length, shift)
    b = box.minimum_image(dx + nx * box_length + ny * shift, dy + ny * box_length, box_length, shift)
    if max(abs(a[0]), abs(a[1])) < 0.5 * box_length * (1 - 1e-6):
        np.testing.assert_allclose(a, b, atol=1e-9 * box_length * 10)


@given(box_sides(), strains())
def test_every_offset_form_matches_the_scalar_one(box_length, strain):
    s = box.offset(strain, box_length)
    assert 0 <= s < box_length
    assert box.offset_jit(strain, box_length) == s
    assert box.offset_array(np.array([strain, strain]), box_length)[1] == s


@st.composite
def unwrapped_frames(draw):
    """(L, strains (F,), unwrapped positions (F, N, 2)) far outside the box, at any strain."""
    box_length = draw(box_sides())
    n_frames, n = draw(st.integers(1, 3)), draw(st.integers(1, 5))
    coord = st.floats(-5 * box_length, 6 * box_length, allow_nan=False) | st.sampled_from(
        [0.0, box_length, -box_length, 0.5 * box_length])
    u = np.array(draw(st.lists(coord, min_size=2 * n * n_frames, max_size=2 * n * n_frames))).reshape(n_frames, n, 2)
    return box_length, np.array([draw(strains()) for _ in range(n_frames)]), u


@given(unwrapped_frames())
def test_wrap_then_unwrap_is_identity_in_every_form(frames):
    box_length, strain, u = frames
    shifts = box.offset_array(strain, box_length)
    pos = np.empty_like(u)
    img = np.empty(u.shape, dtype=np.int64)
    for f in range(u.shape[0]):
        pos[f], img[f] = box.wrap_unwrapped(u[f], box_length, shifts[f])
        jit_pos, jit_img = u[f].copy(), np.zeros_like(img[f])
        box.wrap(jit_pos, jit_img, box_length, shifts[f])  # the jitted, in-place form
        for p in (pos[f], jit_pos):
            assert np.all((0 <= p) & (p < box_length))
        np.testing.assert_allclose(box.unwrap(jit_pos, jit_img, box_length, shifts[f]), u[f],
                                   atol=1e-9 * (box_length + np.abs(u[f]).max()))
    back = box.unwrap(pos, img, box_length, shifts)  # the array form over a leading frame dim
    np.testing.assert_allclose(back, u, atol=1e-9 * (box_length + np.abs(u).max()))
    for f in range(u.shape[0]):
        assert np.array_equal(box.unwrap(pos[f], img[f], box_length, shifts[f]), back[f])
        x, y = pos[f, 0]
        n_x, n_y = img[f, 0]
        assert back[f, 0, 0] == x + (n_x * box_length + n_y * shifts[f])  # the scalar formula
        assert back[f, 0, 1] == y + n_y * box_length


@given(y=st.floats(0, 17.0 - 1e-9), n_y=st.integers(-3, 3), g0=st.floats(0, 20), dg=st.floats(0, 3))
def test_advance_strain_keeps_unwrapped_positions(y, n_y, g0, dg):
    L = 17.0
    pos = np.array([[1.0, y]])
    img = np.array([[0, n_y]], dtype=np.int64)
    before = box.unwrap(pos, img, L, box.offset(g0, L))
    box.advance_strain(img, g0, g0 + dg)
    after = box.unwrap(pos, img, L, box.offset(g0 + dg, L))
    # moving the offset by dg·L moves the images: u_x changes by n_y·dg·L exactly
    np.testing.assert_allclose(after[0, 0] - before[0, 0], n_y * dg * L, atol=1e-7)
