import numpy as np
import pytest

from polyshear.analysis import AnalysisOptions, FieldGrid, analyze
from polyshear.errors import InputError
from polyshear.paired import paired_windows
from polyshear.simulate import run_simulation
from polyshear.spec import SimulationSpec
from polyshear.trajectory import open_trajectory

GRID = FieldGrid(r_max=10.0, n_r=10, n_theta=12, xy_extent=6.0, n_xy=6)
OPTS = AnalysisOptions(grid=GRID, reference_ranges=((1.5, 2.5),), radius_bins=5, far_offset=2.0, far_max=10.0,
                       n_blocks=3)


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    # recorded at a tight tolerance, so that re-running a window at the same settings
    # from the tight warm start reproduces the recorded window
    spec = SimulationSpec(n=300, alpha=3.0, strain_rate=1e-3, strain=0.06, transient=0.01, dt=0.4,
                          solver_tolerance=1e-10)
    path = run_simulation(spec, tmp_path_factory.mktemp("paired") / "t.nc", progress=False)
    return open_trajectory(path)


def test_reference_at_the_recorded_settings_reproduces_the_trajectory(traj):
    out = paired_windows(traj, {"recorded": {}}, n_windows=1000, options=OPTS)
    direct = analyze(traj, OPTS)
    assert out.attrs["n_windows"] == direct["block_windows"].values.sum()
    np.testing.assert_allclose(out["msd"].sel(variant="recorded"), direct["msd"], rtol=1e-6)
    np.testing.assert_allclose(out["a2_far"].sel(variant="recorded"), direct["a2_far"], rtol=1e-5, atol=1e-12)


def test_changes_are_paired_against_the_reference(traj):
    variants = {"reference": {}, "same again": {}, "loose": {"solver_tolerance": 1e-3},
                "half dt": {"dt": 0.2}, "jacobi": {"preconditioner": "jacobi"},
                "mean-field": {"dissipation": "mean-field"}}
    out = paired_windows(traj, variants, n_windows=6, options=OPTS)
    assert list(out["variant"].values) == list(variants)
    for name in ("reference", "same again"):  # deterministic: identical windows, zero change
        assert np.all(np.nan_to_num(out["msd_change"].sel(variant=name).values) == 0)
        assert np.all(np.nan_to_num(out["a2_far_change"].sel(variant=name).values) == 0)

    def rms(name):
        return float(np.sqrt(np.nanmean(out["msd_change"].sel(variant=name).values ** 2)))

    # a loose solve and a halved step move the displacements a little, another model a lot
    assert 0 < rms("loose") < 0.05 and 0 < rms("half dt") < 0.05
    assert rms("mean-field") > 10 * max(rms("loose"), rms("half dt"))
    assert out["solver_iterations"].sel(variant="mean-field") == 0
    assert np.all(out["seconds_per_window"] > 0)


@pytest.mark.parametrize("variants, n_windows, message", [
    ({"more disks": {"n": 400}}, 4, "changes n"),
    ({"a": {}}, 1, "n_windows"),
    ({}, 4, "at least one variant"),
    ({"a": {}, "b": {"dissipation": "none"}}, 4, "dissipation"),
])
def test_bad_variants_are_refused(traj, variants, n_windows, message):
    with pytest.raises(InputError, match=message):
        paired_windows(traj, variants, n_windows=n_windows, options=OPTS)


def test_a_window_that_is_not_whole_frames_is_refused(traj):
    with pytest.raises(InputError, match="whole multiple"):
        paired_windows(traj, {"a": {}}, n_windows=4, options=AnalysisOptions(**{**OPTS.__dict__, "window": 0.0075}))


def test_an_unstable_variant_is_reported_not_raised(traj):
    huge = {"dt": 8.0, "strain_rate": 1e-5}  # 63 steps of dt = 7.9 per window
    out = paired_windows(traj, {"reference": {}, "huge dt": huge}, n_windows=3, options=OPTS)
    assert "dt=8" in str(out["unstable"].sel(variant="huge dt").values)
    assert str(out["unstable"].sel(variant="reference").values) == ""
    assert np.all(np.isnan(out["msd_change"].sel(variant="huge dt")))
    with pytest.raises(InputError, match="reference variant"):
        paired_windows(traj, {"huge dt": huge, "reference": {}}, n_windows=3, options=OPTS)


@pytest.fixture(scope="module")
def through_strain_five(tmp_path_factory):
    # mean-field (no solve: a window re-run at the recorded settings is the recorded one);
    # frames 4.9 .. 5.02 at 25 steps of 2e-4 each: the frame at 4.995 plus the window 0.005
    # rounds to 4.999999999999999, while the run's own strain reaches 5.0 and its images
    # were counted with the offset of 5.0 (0, not L)
    spec = SimulationSpec(n=150, alpha=3.0, strain_rate=5e-4, strain=5.02, transient=4.9, dissipation="mean-field")
    path = run_simulation(spec, tmp_path_factory.mktemp("paired5") / "t.nc", progress=False)
    return open_trajectory(path)


def test_a_window_ending_on_a_whole_strain_keeps_its_images(through_strain_five):
    traj = through_strain_five
    strain = traj["strain"].values
    assert any(np.floor(a + 0.005) != np.floor(b) for a, b in zip(strain[:-1], strain[1:]))  # the case is there
    # at dt 0.28 (0.278 used: 36 steps of 1.39e-4 a frame) the frame at 5.0 is step 36 000, of strain 4.999999999999999
    variants = {"recorded": {}, "half dt": {"dt": 0.2}, "dt 0.28": {"dt": 0.28}}
    per_step = SimulationSpec(dissipation="mean-field", strain_rate=5e-4, dt=0.28).strain_per_step
    assert any(np.floor(s) != np.floor(round(s / per_step) * per_step) for s in strain)
    out = paired_windows(traj, variants, n_windows=1000, options=OPTS)
    direct = analyze(traj, OPTS)
    assert out.attrs["n_windows"] == direct["block_windows"].values.sum()
    np.testing.assert_allclose(out["msd"].sel(variant="recorded"), direct["msd"], rtol=1e-9)
    # other dt: their own strain at each window's start and end, the displacements a dt error away
    for name in ("half dt", "dt 0.28"):
        np.testing.assert_allclose(out["msd"].sel(variant=name), direct["msd"], rtol=0.05)
