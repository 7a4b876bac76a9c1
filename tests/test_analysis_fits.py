import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshear import synthetic
from polyshear.analysis import AnalysisOptions, FieldGrid, analyze, fits

L_FRAMES = 3
GRID = FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6)


def _with_source(a2, seed, strain0=0.4, n=150, mirror=False, noise=0.0, frames=L_FRAMES):
    """Random disks; the largest one (alone in its reference range) drives an A₂ field.

    ``mirror`` reflects y → L − y of the initial positions and of every nonaffine
    increment; the affine shear keeps its sign, so only the first window is an exact
    mirror image of the unmirrored one (use frames=1 to compare).
    """
    rng = np.random.default_rng(seed)
    radius = np.full(n, 1.0)
    radius[0] = 2.5
    L = 20.0
    u0 = rng.random((n, 2)) * L
    strain = strain0 + 0.005 * np.arange(frames + 1)
    u = np.empty((strain.size, n, 2))
    u[0] = u0
    for k in range(frames):
        s = L * (strain[k] % 1.0)
        pos, _ = synthetic.wrap_unwrapped(u[k], L, s)
        inc = synthetic.quadrupole_increments(pos, L, s, [0], a2) + noise * rng.standard_normal((n, 2))
        u[k + 1] = u[k] + inc
        u[k + 1, :, 0] += 0.005 * u[k, :, 1]
    if mirror:  # y → L − y of every position and every nonaffine increment
        na = np.diff(u, axis=0)
        na[..., 0] -= 0.005 * u[:-1, :, 1]
        m = u[0].copy()
        m[:, 1] = L - m[:, 1]
        na[..., 1] *= -1
        u = synthetic.integrate(m, strain, na)
    return synthetic.from_unwrapped(u, strain, radius, L)


def _run(ds, **kw):
    opts = dict(grid=GRID, reference_ranges=((2.4, 2.6),), radius_bins=(0.9, 1.1, 2.6), far_offset=1.0,
                far_max=8.0, n_blocks=3, chunk_windows=2)
    opts.update(kw)
    return analyze(ds, AnalysisOptions(**opts))


@settings(max_examples=10)
@given(a2=st.floats(-0.05, 0.05).filter(lambda v: abs(v) > 1e-4), seed=st.integers(0, 500),
       strain0=st.floats(0, 5))
def test_a_known_a2_pattern_is_recovered_with_its_sign(a2, seed, strain0):
    res = _run(_with_source(a2, seed, strain0))
    got = res["a2"].sel(reference="2.4-2.6").values
    filled = res["radial_flow_count"].sel(reference="2.4-2.6").sum("theta").values > 0
    np.testing.assert_allclose(got[filled], a2, rtol=1e-7)
    # the paper's meaning: A₂ < 0 ⇔ outward (positive radial flow) in the compressive upper-left quadrant
    upper_left = res["radial_flow"].sel(reference="2.4-2.6").sel(theta=slice(np.pi / 2, np.pi)).mean().item()
    assert np.sign(upper_left) == -np.sign(a2)


@settings(max_examples=8)
@given(seed=st.integers(0, 500), strain0=st.floats(0, 5))
def test_pure_affine_motion_gives_zero_field_and_zero_a2(seed, strain0):
    res = _run(_with_source(0.0, seed, strain0))
    for name in ("radial_flow", "flow_x", "flow_y", "a2", "size_a2", "msd"):
        vals = res[name].values
        np.testing.assert_allclose(vals[np.isfinite(vals)], 0.0, atol=1e-9)


@settings(max_examples=8)
@given(seed=st.integers(0, 500), strain0=st.integers(0, 10).map(lambda k: k / 2))
def test_mirroring_y_flips_a2_and_flow_y_and_keeps_msd(seed, strain0):
    # y → −y maps the Lees–Edwards lattice with offset s to the one with −s: the same
    # lattice only when s is 0 or L/2 at the window start, i.e. strain0 a multiple of 1/2
    a = _run(_with_source(-0.02, seed, strain0, noise=0.01, frames=1))
    b = _run(_with_source(-0.02, seed, strain0, noise=0.01, mirror=True, frames=1))
    np.testing.assert_allclose(b["msd"], a["msd"], rtol=1e-9)
    np.testing.assert_allclose(b["a2"], -a["a2"], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(b["size_a2"], -a["size_a2"], rtol=1e-6, atol=1e-12)
    # flow_x(x, y) → flow_x(x, −y), flow_y(x, y) → −flow_y(x, −y); counts mirror too
    np.testing.assert_array_equal(b["flow_count"].values, a["flow_count"].values[:, :, ::-1])
    np.testing.assert_allclose(b["flow_x"].values, a["flow_x"].values[:, :, ::-1], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(b["flow_y"].values, -a["flow_y"].values[:, :, ::-1], rtol=1e-6, atol=1e-12)


def test_empty_bins_give_nan_with_zero_counts_not_errors():
    res = _run(_with_source(-0.02, 0, n=8))
    empty = res["radial_flow_count"].values == 0
    assert empty.any()
    assert np.all(np.isnan(res["radial_flow"].values[empty]))
    assert res["disk_count"].values.tolist() == [7, 1]


@given(beta=st.floats(-2, 2), a=st.floats(0.1, 10))
def test_power_law_recovers_its_exponent(beta, a):
    r = np.geomspace(0.5, 5, 8)
    got, err, pref = fits.power_law(r, a * r**beta, 0.01 * a * r**beta)
    assert got == pytest.approx(beta, abs=1e-9) and pref == pytest.approx(a, rel=1e-9)


@given(root=st.floats(0.8, 3.0), curv=st.floats(-0.5, 0.5))
def test_zero_crossing_of_a_falling_quadratic(root, curv):
    r = np.linspace(0.5, 3.5, 9)
    y = -(r - root) + curv * (r - root) ** 2 * 0.1
    got, coef, reason = fits.zero_crossing(r, y)
    assert reason == "" and got == pytest.approx(root, abs=1e-9)


def test_no_zero_crossing_is_nan_with_a_reason():
    got, _, reason = fits.zero_crossing(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.5]))
    assert np.isnan(got) and "stays positive" in reason
    got, _, reason = fits.zero_crossing(np.array([1.0]), np.array([1.0]))
    assert np.isnan(got) and "only 1" in reason


def test_fraction_above_rstar_at_alpha_10_from_the_distribution():
    _, frac = fits.fraction_above(np.array([1.0]), 1.7, "exponential", 10.0)
    assert frac == pytest.approx(0.0908, abs=5e-4)  # the paper's "9 %" at R* ≈ 1.7


@given(beta=st.floats(-2, 2), r1=st.floats(0.3, 1.0), ratio=st.floats(1.2, 5.0), e1=st.floats(1e-3, 0.1),
       e2=st.floats(1e-3, 0.1))
def test_power_law_through_two_points_carries_their_propagated_error(beta, r1, ratio, e1, e2):
    r = np.array([r1, r1 * ratio])
    value = r**beta
    got, err, _ = fits.power_law(r, value, value * np.array([e1, e2]))
    assert got == pytest.approx(beta, abs=1e-9)
    assert err == pytest.approx(np.hypot(e1, e2) / np.log(ratio), rel=1e-9)
    assert np.isnan(fits.power_law(r, value)[1])  # no errors given: none to propagate
