import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear import box, schema, synthetic
from polyshear.errors import InputError


@given(strain0=st.floats(0, 60), seed=st.integers(0, 2**16))
def test_wrapping_gives_positions_in_the_box_and_unwraps_exactly(strain0, seed):
    rng = np.random.default_rng(seed)
    L = 13.0
    u = rng.normal(scale=40, size=(30, 2))
    s = box.offset(strain0, L)
    pos, img = synthetic.wrap_unwrapped(u, L, s)
    assert np.all((pos >= 0) & (pos < L))
    np.testing.assert_allclose(box.unwrap(pos, img, L, s), u, atol=1e-9)


def test_synthetic_trajectory_is_schema_valid_and_roundtrips(tmp_path):
    ds = synthetic.synthetic_trajectory(n=50, n_frames=4, first_strain=2.99, a2=-0.01, noise=1e-3)
    schema.validate(ds, "trajectory")
    ds.to_netcdf(tmp_path / "t.nc")
    from polyshear import open_trajectory

    back = open_trajectory(tmp_path / "t.nc").load()
    np.testing.assert_array_equal(back["position"].values, ds["position"].values)
    np.testing.assert_array_equal(back["image"].values, ds["image"].values)


def test_images_follow_lees_edwards_across_an_integer_strain():
    # a disk sitting above the box (n_y = 1) keeps its unwrapped x when γ crosses 3
    u = np.array([[[5.0, 15.0], [2.0, 2.0]], [[5.0, 15.0], [2.0, 2.0]]])
    ds = synthetic.from_unwrapped(u, np.array([2.999, 3.004]), np.array([1.0, 1.0]), 10.0)
    s = ds["le_offset"].values
    un = box.unwrap(ds["position"].values, ds["image"].values, 10.0, s)
    np.testing.assert_allclose(un, u, atol=1e-12)
    assert ds["image"].values[0, 0, 1] == 1 and s[1] < s[0]


def test_unequal_frame_spacing_is_refused():
    u = np.zeros((3, 2, 2)) + 1.0
    with pytest.raises(InputError, match="equally spaced"):
        synthetic.from_unwrapped(u, np.array([0.0, 0.005, 0.02]), np.ones(2), 10.0)


def test_quadrupole_has_the_paper_sign():
    # A2 < 0: outward at upper-left (compressive), inward at upper-right (extensional)
    L = 40.0
    pos = np.array([[20.0, 20.0], [17.0, 23.0], [23.0, 23.0]])
    inc = synthetic.quadrupole_increments(pos, L, 0.0, [0], a2=-0.1)
    assert np.allclose(inc[0], 0)
    out_ul = inc[1] @ (pos[1] - pos[0])
    out_ur = inc[2] @ (pos[2] - pos[0])
    assert out_ul > 0 and out_ur < 0
