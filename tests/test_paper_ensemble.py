"""`--set seeds=K` and `--preset ensemble`: every system pooled over K seeds, numbers.json /
numbers.md with between-run errors and a verdict on each claim of the paper (synthetic
trajectories, inline, seconds)."""

import json

import numpy as np
import pytest
import xarray as xr

from polyshear.paper import catalog, make, presets, steps
from polyshear.paper.paths import Layout

TINY = ["source=synthetic", "n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2",
        "field_extent=5", "size_bins=6", "n_blocks=4"]


def test_the_ensemble_preset_runs_six_seeds_everywhere_and_seeds_broadest_sets_alpha_10_apart():
    s = presets.resolve("ensemble")
    assert all(s.run_seeds(name) == list(range(6)) for name in presets.SYSTEMS)
    apart = presets.resolve("ensemble", ["seeds_broadest=9"])
    assert apart.run_seeds("alpha10") == list(range(9)) and apart.run_seeds("alpha3") == list(range(6))
    assert (s.n, s.strain, s.size_bins, s.r_max, s.far_offset) == (2500, 10.0, 12, 40.0, 6.0)
    assert presets.resolve("quick", ["seeds=3", "seed=5"]).run_seeds("bidisperse") == [5, 6, 7]
    with pytest.raises(ValueError, match="seeds"):
        presets.resolve("quick", ["seeds=0"])


def test_a_variant_of_the_run_stays_one_run():
    s = presets.resolve("quick", ["seeds=3"])
    assert len(steps.results(s, "alpha10").inputs) == 3
    assert len(steps.results(s, "alpha10", sim_changes={"dt": 0.2}).inputs) == 1


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    layout = Layout(tmp_path_factory.mktemp("ensemble"))
    settings = presets.resolve("ensemble", [*TINY, "seeds=3", "seeds_broadest=4"])
    make.make(settings, catalog.select(["numbers", "fig2a", "fig4b"]), layout, progress=False)
    return layout, settings


def test_every_system_is_pooled_with_between_run_errors(built):
    layout, settings = built
    doc = json.loads(layout.numbers_json.read_text())
    for name, entry in doc["systems"].items():
        assert entry["n_runs"] == (4 if name == "alpha10" else 3)
        for m in (entry["beta"], entry["r_star"], entry["fraction_above_r_star"]["sampled"]):
            if m["value"] is not None and m["uncertainty"] is not None:
                assert m["error"] == f"between-run ({entry['n_runs']} runs)", (name, m)
    step = steps.results(settings, "alpha10")
    with xr.open_dataset(step.data(layout)) as res:
        assert list(res["run_seeds"].values) == [0, 1, 2, 3] and int(res["n_runs"]) == 4
        beta = float(res["beta_error_between_runs"])
        if np.isfinite(float(doc["systems"]["alpha10"]["beta"]["value"] or np.nan)):
            assert doc["systems"]["alpha10"]["beta"]["uncertainty"] == pytest.approx(beta)


def test_each_claim_has_a_verdict_in_standard_errors(built):
    layout, _ = built
    doc = json.loads(layout.numbers_json.read_text())
    assert len(doc["claims"]) == 9  # six of the arXiv text, three of the published energy result
    for c in doc["claims"]:
        if c["paper"] == "0.84-0.86":  # φ_c: a range, decided per system
            assert c["verdict"].split(":")[0] in ("confirmed", "not confirmed", "not decided")
        elif c["sigmas"] is None:
            assert c["verdict"].startswith("not decided")
        elif c["paper"] == "lower":
            assert c["verdict"].startswith("lower" if c["sigmas"] < -2 else "not lower")
        else:
            confirmed = abs(c["sigmas"]) <= 2 if c["paper"] != "grows" else c["sigmas"] > 2
            assert c["verdict"].startswith("confirmed" if confirmed else "not confirmed")
            if c["paper"] != "grows":
                assert c["sigmas"] == pytest.approx((c["ours"] - c["paper"]) / c["uncertainty"])
    md = layout.numbers_md.read_text()
    assert "## The paper's claims" in md and "between-run (4 runs)" in md


def test_fewer_than_three_runs_say_so_in_words(tmp_path):
    layout = Layout(tmp_path)
    settings = presets.resolve("quick", [*TINY, "seeds=2"])
    make.make(settings, catalog.select(["numbers"]), layout, progress=False)
    doc = json.loads(layout.numbers_json.read_text())
    entry = doc["systems"]["alpha5"]
    assert entry["n_runs"] == 2
    assert entry["r_star"]["error"] == "within-run error only (2 runs: no between-run error)"
    assert "within-run error only" in layout.numbers_md.read_text()
    with xr.open_dataset(steps.results(settings, "alpha5").data(layout)) as res:
        assert "fewer than 3 runs" in res.attrs["between_run_error"]


def test_progress_counts_runs_and_estimates_the_time_left():
    from polyshear.paper import pipeline

    s = presets.resolve("quick", [*TINY, "seeds=2"])
    sims = [steps.simulation(s, "alpha10", seed=k) for k in range(4)]
    other = steps.analysis(s, "accumulate", "alpha10")
    clock = pipeline._RunClock([*sims, other])
    assert clock(other).startswith("runs 0/4 |")
    text = clock(sims[0])
    assert text.startswith("runs 1/4, ETA ") and " min " in text
    for step in sims[1:]:
        text = clock(step)
    assert text.startswith("runs 4/4 |")
