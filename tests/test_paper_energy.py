"""The energy steps of the paper pipeline (`polyshear.paper.energy`): a run's dissipation
record against the trajectory it comes from, pooling over seeds against a brute-force
reference, and the figure and numbers built from them."""

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import polyshear
from polyshear.paper import energy, energy_numbers
from polyshear.spec import SimulationSpec


@st.composite
def run_records(draw):
    """Dissipation records of 1-6 runs: per-area means with within-run errors."""
    k = draw(st.integers(1, 6))
    values = draw(st.lists(st.floats(1e-7, 1e-3), min_size=k, max_size=k))
    errors = draw(st.lists(st.floats(1e-9, 1e-4), min_size=k, max_size=k))
    return [dict(phi=0.93, per_area={"dissipation": dict(value=v, error=e)}) for v, e in zip(values, errors)]


@given(run_records())
def test_pooled_error_is_between_runs_from_three_and_within_below(records):
    p = energy.pooled(records)
    values = np.array([r["per_area"]["dissipation"]["value"] for r in records])
    k = len(values)
    assert p["n_runs"] == k and math.isclose(p["value"], values.mean(), rel_tol=1e-12)
    if k >= 3:  # the leave-one-run-out jackknife of a mean is s/√k
        assert p["error"].startswith("between-run")
        assert math.isclose(p["uncertainty"], values.std(ddof=1) / math.sqrt(k), rel_tol=1e-9, abs_tol=1e-30)
    else:
        errors = np.array([r["per_area"]["dissipation"]["error"] for r in records])
        assert p["error"].startswith("within-run error only")
        assert math.isclose(p["uncertainty"], math.sqrt((errors**2).sum()) / k, rel_tol=1e-12)


@given(run_records())
def test_pooled_is_invariant_to_run_order(records):
    a, b = energy.pooled(records), energy.pooled(records[::-1])
    assert math.isclose(a["value"], b["value"], rel_tol=1e-12)
    assert math.isclose(a["uncertainty"], b["uncertainty"], rel_tol=1e-9)


def test_pooled_without_data_says_why():
    p = energy.pooled([dict(note="no energy variables (x): a synthetic or pre-0.4 trajectory")])
    assert p["value"] is None and "synthetic" in p["reason"]
    assert energy.by_radius([dict(note="x")]) == {}


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    from polyshear.simulate import run_simulation

    out = tmp_path_factory.mktemp("energy") / "run.nc"
    spec = SimulationSpec(distribution="exponential", alpha=5.0, n=120, strain=0.12, transient=0.02,
                          strain_rate=1e-2, seed=3)
    run_simulation(spec, out, progress=False)
    return out


def test_dissipation_record_matches_the_trajectory(contact_run, tmp_path):
    import xarray as xr

    out = tmp_path / "d.json"
    energy.dissipation_step(dict(n_blocks=4, size_bins=5, disk_frames=3), [contact_run], out)
    doc = json.loads(out.read_text())
    with xr.open_dataset(contact_run) as ds:
        total = (ds.dissipation_contact + ds.dissipation_drag).values
        n, box = ds.attrs["n"], ds.attrs["box_length"]
    d = doc["per_disk"]["dissipation"]
    assert math.isclose(d["value"], total.mean(), rel_tol=1e-12)
    assert math.isclose(doc["per_area"]["dissipation"]["value"], total.mean() * n / box**2, rel_tol=1e-12)
    assert d["value"] > 0 and d["error"] > 0
    parts = doc["per_disk"]["dissipation_contact"]["value"] + doc["per_disk"]["dissipation_drag"]["value"]
    assert math.isclose(parts, d["value"], rel_tol=1e-12)
    by = doc["by_radius"]
    assert sum(by["count"]) == n and len(by["frames"]) == 3
    # every disk's dissipation averaged over the sampled frames, weighted by bin counts, is the
    # recomputed total per disk: close to the recorded one at those frames (the solve's tolerance)
    weighted = sum(c * v for c, v in zip(by["count"], by["per_disk"]) if v is not None) / n
    recorded = total[by["frames"]].mean()
    assert abs(weighted / recorded - 1) < 0.02


def test_dissipation_record_of_a_synthetic_trajectory_says_so(tmp_path):
    from polyshear.synthetic import synthetic_trajectory

    path = tmp_path / "syn.nc"
    ds = synthetic_trajectory(n=60, n_frames=5, alpha=2.0)
    ds.attrs["seed"] = 0
    ds.to_netcdf(path)
    out = tmp_path / "d.json"
    energy.dissipation_step(dict(n_blocks=2, size_bins=3, disk_frames=2), [path], out)
    doc = json.loads(out.read_text())
    assert "synthetic" in doc["note"] and "per_area" not in doc


def test_claims_decide_lower_from_the_difference():
    def sys(v, e, phi_c=0.85):
        m = dict(value=v, uncertainty=e, error="between-run (4 runs)")
        return dict(energy=dict(phi_c=dict(value=phi_c, uncertainty=0.001), fixed_phi=dict(per_area=m),
                                fixed_distance=dict(per_area=dict(m, value=v * 1.01))))

    rows = energy_numbers.claims({"alpha2": sys(3.0, 0.05), "alpha10": sys(2.7, 0.05, phi_c=0.863)})
    assert rows[0]["verdict"].startswith("lower") and rows[0]["sigmas"] < -2
    assert rows[2]["verdict"].startswith("not confirmed")  # 0.863 is outside 0.84-0.86 by > 2 errors
    rows = energy_numbers.claims({"alpha2": sys(3.0, 0.5), "alpha10": sys(2.7, 0.5)})
    assert rows[0]["verdict"].startswith("not lower") and rows[2]["verdict"].startswith("confirmed")


@pytest.mark.slow
def test_fig5_and_numbers_from_simulated_runs(tmp_path):
    """The whole path on tiny mean-field runs: φ_c per system, runs at φ_c + distance, their
    dissipation in numbers.json and fig5 drawn."""
    from polyshear.paper import catalog, make, presets
    from polyshear.paper.paths import Layout

    tiny = ["n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2", "field_extent=5",
            "size_bins=6", "n_blocks=4", "dissipation=mean-field", "jamming_n=64", "jamming_seeds=2", "disk_frames=4"]
    settings = presets.resolve("quick", tiny)
    layout = Layout(tmp_path)
    summary = make.make(settings, catalog.select(["fig5", "numbers"]), layout, progress=False)
    assert {p.name for p in summary.outputs} >= {"fig5.png", "fig5.pdf", "numbers.json", "numbers.md"}
    doc = json.loads(layout.numbers_json.read_text())
    assert doc["steps_made_by"] == [polyshear.__version__]  # the versions of every entry it was drawn from
    for name, entry in doc["systems"].items():
        e = entry["energy"]
        assert 0.80 < e["phi_c"]["value"] < 0.90 and len(e["phi_c"]["per_seed"]) == 2, name
        for which in ("fixed_phi", "fixed_distance"):
            assert e[which]["per_area"]["value"] > 0 and e[which]["per_area"]["error"].startswith("within-run")
        assert e["fixed_distance"]["per_area"]["phi"] == [round(e["phi_c"]["value"] + 0.075, 6)]
        assert e["fixed_phi"]["per_area"]["phi"] == [0.93]
        assert e["fixed_phi"]["drag_share"] == pytest.approx(1.0)  # mean-field: all of D is the drag
    claims = {c["claim"]: c for c in doc["claims"]}
    assert any(k.startswith("broadest (alpha = 10) dissipates less") for k in claims)
