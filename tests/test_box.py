import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import box

L = 17.0
coords = st.floats(-3 * L, 4 * L, allow_nan=False)


@given(x=coords, y=coords, strain=st.floats(0, 1e4, allow_nan=False))
def test_wrap_then_unwrap_is_identity(x, y, strain):
    s = box.offset(strain, L)
    pos = np.array([[x, y]])
    img = np.zeros((1, 2), dtype=np.int64)
    box.wrap(pos, img, L, s)
    assert 0 <= pos[0, 0] < L and 0 <= pos[0, 1] < L
    np.testing.assert_allclose(box.unwrap(pos, img, L, s)[0], [x, y], atol=1e-9)


@given(strain=st.floats(0, 1e4, allow_nan=False))
def test_strain_and_strain_plus_one_give_the_same_offset(strain):
    assert box.offset(strain, L) == pytest.approx(box.offset(strain + 1.0, L), abs=1e-7)
    assert 0 <= box.offset(strain, L) < L


@given(dx=coords, dy=coords, strain=st.floats(0, 50, allow_nan=False), nx=st.integers(-3, 3), ny=st.integers(-3, 3))
def test_minimum_image_is_invariant_under_image_vectors(dx, dy, strain, nx, ny):
    s = box.offset(strain, L)
    a = box.minimum_image(dx, dy, L, s)
    b = box.minimum_image(dx + nx * L + ny * s, dy + ny * L, L, s)
    np.testing.assert_allclose(a, b, atol=1e-8)
    assert abs(a[1]) <= L / 2 + 1e-9 and abs(a[0]) <= L / 2 + 1e-9


@given(y=st.floats(0, L - 1e-9), n_y=st.integers(-3, 3), g0=st.floats(0, 20), dg=st.floats(0, 3))
def test_advance_strain_keeps_unwrapped_positions(y, n_y, g0, dg):
    pos = np.array([[1.0, y]])
    img = np.array([[0, n_y]], dtype=np.int64)
    before = box.unwrap(pos, img, L, box.offset(g0, L))
    box.advance_strain(img, g0, g0 + dg)
    after = box.unwrap(pos, img, L, box.offset(g0 + dg, L))
    # moving the offset by dg·L moves the images: u_x changes by n_y·dg·L exactly
    np.testing.assert_allclose(after[0, 0] - before[0, 0], n_y * dg * L, atol=1e-7)
