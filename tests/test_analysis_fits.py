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


# ---- the error formula and the far-field window, pinned end to end ----------------------

def _noisy_run(n_frames, seed):
    return synthetic.synthetic_trajectory(n=400, n_frames=n_frames, alpha=5.0, a2=-0.02, n_sources=4,
                                          noise=0.02, seed=seed)


WIDE = FieldGrid(r_max=12.0, n_r=12, n_theta=12, xy_extent=6.0, n_xy=6)
EDGES = (0.5, 0.8, 1.3, 2.6)


@settings(max_examples=4)
@given(blocks=st.sampled_from([2, 3, 4, 6, 12]), seed=st.integers(0, 50))
def test_msd_error_is_the_block_jackknife_with_its_b_minus_1_over_b_factor(blocks, seed):
    # 12 one-frame windows in equal blocks: the jackknife of the pooled mean is then exactly
    # std(block means, ddof=1)/√B (a 1/B factor would give (B−1)× less variance)
    ds = _noisy_run(13, seed)
    res = analyze(ds, AnalysisOptions(grid=WIDE, radius_bins=EDGES, reference_ranges=((2.0, 2.6),),
                                      far_offset=1.0, far_max=12.0, n_blocks=blocks, chunk_windows=3))
    from polyshear.analysis import nonaffine_displacement

    sq = (nonaffine_displacement(ds).values ** 2).sum(-1)  # (window, particle)
    bin_of = np.searchsorted(EDGES, ds["radius"].values, side="right") - 1
    block_means = np.array([[sq[w0:w0 + 12 // blocks][:, bin_of == b].mean() for b in range(3)]
                            for w0 in range(0, 12, 12 // blocks)])
    want = block_means.std(axis=0, ddof=1) / np.sqrt(blocks)
    np.testing.assert_allclose(res["msd"].values, block_means.mean(axis=0), rtol=1e-9)
    np.testing.assert_allclose(res["msd_error"].values, want, rtol=1e-6)


def test_the_far_field_starts_at_r_i_plus_6_and_ends_at_40_by_default():
    from polyshear.analysis import cli as analysis_cli

    assert fits.far_field.__defaults__ == (6.0, 40.0)
    assert (AnalysisOptions().far_offset, AnalysisOptions().far_max) == (6.0, 40.0)
    parser = __import__("argparse").ArgumentParser()
    analysis_cli.add_arguments(parser)
    args = parser.parse_args(["t.nc", "--out", "r.nc"])
    assert (args.far_offset, args.far_max) == (6.0, None)  # None: min(40, L/2), polyshear.analysis.keywords
    # bin centres 0.5 … 39.5: for R_i = 2 the window is 8.5 … 39.5, so a value placed at
    # r = 7.5 (inside R_i + 5) or at 40.5 must not count
    r = np.arange(41) + 0.5
    a2 = np.where(r < 8.0, 1.0, 0.0) + np.where(r > 40.0, 5.0, 0.0)
    mean, used = fits.far_field(a2, r, np.array([2.0]))
    assert mean[0] == 0.0 and used[0] == 32
    assert fits.far_field(a2, r, np.array([2.0]), offset=5.0)[0][0] > 0


@settings(max_examples=3)
@given(seed=st.integers(0, 50))
def test_analyze_averages_a2_over_r_i_plus_far_offset_to_far_max(seed):
    # with the far field defined by the default offset of 6: the bins' mean over centres
    # in [R̄ + 6, far_max] of the same run's A₂(R_i, r), and not over [R̄ + 5, far_max]
    res = analyze(_noisy_run(4, seed), AnalysisOptions(grid=WIDE, radius_bins=EDGES, reference_ranges=((2.0, 2.6),),
                                                       far_max=12.0, n_blocks=3, chunk_windows=1))
    r = res["r"].values
    for k, rbar in enumerate(res["radius_mean"].values):
        a2 = res["size_a2"].values[k]
        inside = (r >= rbar + 6.0) & (r <= 12.0) & np.isfinite(a2)
        assert res["a2_far"].values[k] == pytest.approx(a2[inside].mean(), rel=1e-12)
        wider = (r >= rbar + 5.0) & (r <= 12.0) & np.isfinite(a2)
        assert res["a2_far"].values[k] != pytest.approx(a2[wider].mean(), rel=1e-6)


# ---- R* estimators -------------------------------------------------------------------------

@st.composite
def far_fields(draw):
    """(mean radii, far-field values, disk counts) of a falling quadratic plus noise."""
    k = draw(st.integers(4, 12))
    radius = np.geomspace(0.55, draw(st.floats(3.0, 5.0)), k)
    root, curv = draw(st.floats(1.2, 2.5)), draw(st.floats(-0.004, 0.004))
    noise = np.array(draw(st.lists(st.floats(-1e-3, 1e-3), min_size=k, max_size=k)))
    counts = np.array(draw(st.lists(st.integers(1, 800), min_size=k, max_size=k)))
    return radius, -0.02 * (radius - root) + curv * (radius - root) ** 2 + noise, counts


@given(data=far_fields(), split=st.integers(0, 11), scale=st.integers(2, 7))
def test_count_weighted_rstar_is_unchanged_by_splitting_a_bin_or_scaling_the_counts(data, split, scale):
    # the property that makes it a binned form of the per-disk fit: a bin cut in two halves
    # at the same radius (or every count multiplied) gives the same fit
    radius, value, counts = data
    base = fits.rstar_count_weighted(radius, value, counts)
    j = split % radius.size
    assume_even = counts[j] * 2
    r2, v2 = np.insert(radius, j, radius[j]), np.insert(value, j, value[j])
    c2 = np.insert(counts * 2, j, assume_even // 2)
    c2[j + 1] = assume_even // 2
    for got in (fits.rstar_count_weighted(r2, v2, c2), fits.rstar_count_weighted(radius, value, scale * counts)):
        np.testing.assert_allclose(got[1], base[1], rtol=1e-7, atol=1e-12)
        assert got[0] == pytest.approx(base[0], rel=1e-7, nan_ok=True)


@given(data=far_fields(), errors=st.lists(st.floats(1e-4, 1e-2), min_size=12, max_size=12))
def test_error_weighted_rstar_is_the_old_fit_weighted_by_one_over_the_error(data, errors):
    radius, value, _ = data
    err = np.array(errors[:radius.size])
    got = fits.rstar_error_weighted(radius, value, err)
    want = fits.zero_crossing(radius, value, err)
    assert got[0] == pytest.approx(want[0], nan_ok=True) and got[2] == want[2]
    # fewer than 2 usable errors: unweighted, as the pipeline did
    none = np.full(radius.size, np.nan)
    assert fits.rstar_error_weighted(radius, value, none)[0] == pytest.approx(fits.zero_crossing(radius, value)[0],
                                                                                nan_ok=True)


@given(data=far_fields())
def test_count_weighted_beta_ignores_the_error_bars(data):
    radius, _, counts = data
    value = 0.3 * radius**-0.2
    beta, _, a = fits.power_law_count_weighted(radius, value, counts)
    assert beta == pytest.approx(-0.2, abs=1e-9) and a == pytest.approx(0.3, rel=1e-9)
