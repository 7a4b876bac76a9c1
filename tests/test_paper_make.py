"""Every scene end to end on synthetic trajectories (inline, seconds): outputs, numbers.json,
recomputing only what a changed parameter touches, interrupted figure writes."""

import json

import numpy as np
import pytest
import xarray as xr

from polyshear.paper import catalog, make, presets, steps, style
from polyshear.paper.paths import Layout

SYNTH = ["source=synthetic", "n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2",
         "field_extent=5", "size_bins=6", "n_blocks=4", "trade_n=150,170", "trade_dt=0.1,0.2", "trade_strain=0.25,0.3",
         "trade_tolerance=1e-6,1e-4", "trade_seeds=2"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    layout = Layout(tmp_path_factory.mktemp("paper"))
    settings = presets.resolve("quick", SYNTH)
    summary = make.make(settings, catalog.select(None), layout, progress=False)
    return layout, settings, summary


def test_every_scene_writes_its_files(built):
    layout, _, summary = built
    names = {p.name for p in summary.outputs}
    for scene in catalog.registry().values():
        if scene.kind == "figure":
            assert {f"{scene.name}.png", f"{scene.name}.pdf"} <= names
    assert {"numbers.json", "numbers.md", "trade.png", "trade.pdf", "trade.json", "trade.md"} <= names
    assert all(p.is_file() and p.stat().st_size > 200 for p in summary.outputs)
    assert not [p for p in layout.out.rglob(".*tmp*")]  # no temporary files left


def test_numbers_json_structure(built):
    layout, settings, _ = built
    doc = json.loads(layout.numbers_json.read_text())
    assert set(doc["systems"]) == set(presets.SYSTEMS)
    assert doc["settings"]["n"] == settings.n and doc["preset"] == "quick"
    for name, entry in doc["systems"].items():
        measured = [entry["delta"]["sampled"], entry["beta"], entry["r_star"],
                    entry["fraction_above_r_star"]["sampled"], entry["fraction_above_r_star"]["distribution"]]
        for m in measured:
            assert set(m) == {"value", "uncertainty", "error", "resolved", "reason"}
            assert m["resolved"] == (m["reason"] is None)
            if m["resolved"]:
                assert m["value"] is not None and m["uncertainty"] is not None and m["uncertainty"] >= 0
        assert entry["n_runs"] == 1 and entry["r_star"]["error"].startswith("within-run error only")
        assert abs(entry["delta"]["distribution"] - entry["paper"]["delta"]) < 5e-4
        assert entry["run"]["n"] == (settings.n_bidisperse if name == "bidisperse" else settings.n)
    assert doc["systems"]["alpha10"]["paper"] == {"delta": 0.498, "beta": -0.18, "r_star": 1.7, "fraction_above": 0.09}
    table, claims = layout.numbers_md.read_text().split("## The paper's claims")
    table, energy_table = table.split("## Jamming point and dissipation rate")
    assert table.count("\n| ") == 7 and energy_table.count("\n| ") == 7  # header + six systems, each
    assert "within-run error only" in table and claims.count("\n| ") == 1 + len(doc["claims"]) == 10
    assert all("energy" in e and set(e["energy"]) == {"phi_c", "fixed_phi", "fixed_distance"}
               for e in doc["systems"].values())
    unresolved = [m for e in doc["systems"].values() for m in (e["beta"], e["r_star"]) if not m["resolved"]]
    assert all("unresolved" in table for _ in unresolved)


def test_second_run_hits_the_cache_and_opens_each_result_once(built, monkeypatch):
    layout, settings, summary = built
    opened = []
    open_result = make.open_result
    monkeypatch.setattr(make, "open_result", lambda step, *args: opened.append(step.key) or open_result(step, *args))
    again = make.make(settings, catalog.select(None), layout, progress=False)
    assert again.report.count("computed") == 0
    assert again.report.count("hits") == summary.report.count("computed")
    wanted = [s.key for named in make.plan(catalog.select(None), settings).values() for s in named.values()]
    assert sorted(opened) == sorted(set(wanted)) and len(wanted) > len(opened)  # scenes share results


def test_changed_analysis_parameter_recomputes_only_analyses(built):
    layout, settings, _ = built
    changed = presets.resolve("quick", [*SYNTH, "size_bins=5"])
    report = make.make(changed, catalog.select(["fig2a", "fig1a"]), layout, progress=False).report
    assert report.count("computed", "synthetic") == 0 and report.count("computed", "snapshot") == 0
    assert report.count("computed", "accumulate") == 6 and report.count("computed", "results") == 6
    with xr.open_dataset(steps.results(changed, "alpha10").data(layout)) as res:
        assert res.sizes["radius_bin"] == 5


def test_changed_run_parameter_recomputes_that_run_only(built):
    layout, settings, _ = built
    changed = presets.resolve("quick", [*SYNTH, "n_bidisperse=160"])
    report = make.make(changed, catalog.select(["fig3"]), layout, progress=False).report
    assert [s.params["distribution"] for s in report.computed if s.kind == "synthetic"] == ["bidisperse"]
    assert report.count("computed", "accumulate") == 1 and report.count("hits", "accumulate") == 1


def test_interrupted_figure_write_leaves_old_files_and_no_temporaries(built, monkeypatch):
    layout, settings, _ = built
    png = layout.figure("fig2a", "png")
    before = png.read_bytes()

    def crash(self, fname, *args, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"half a figure")
        raise KeyboardInterrupt

    monkeypatch.setattr("matplotlib.figure.Figure.savefig", crash)
    with pytest.raises(KeyboardInterrupt):
        make.make(settings, catalog.select(["fig2a"]), layout, progress=False)
    assert png.read_bytes() == before
    assert not [p for p in layout.out.glob(".*")]


def test_pooling_and_prefixes_are_block_sums(built):
    layout, settings, _ = built
    acc0, attrs0 = steps.load_sums(steps.analysis(settings, "accumulate", "alpha10").data(layout))
    acc1, _ = steps.load_sums(steps.analysis(settings, "accumulate", "alpha10", sim_changes={"seed": 1}).data(layout))
    from polyshear.analysis import ensemble

    pooled, attrs = ensemble.concatenate([(acc0, attrs0), (acc1, {**attrs0, "seed": 1})])
    assert attrs["seed"] == "0,1"
    for key, val in acc0["sums"].items():
        assert np.array_equal(pooled["sums"][key], np.concatenate([val, acc1["sums"][key]]))
    assert pooled["n_windows"] == acc0["n_windows"] + acc1["n_windows"]
    [(first, attrs)] = steps.first_blocks([(acc0, attrs0)], blocks=2)
    assert first["n_windows"] == acc0["block_windows"][:2].sum() and attrs["kept_blocks"] == 2
    assert np.array_equal(first["sums"]["msd"], acc0["sums"]["msd"][:2])


def test_style_colours_cover_every_system():
    assert set(style.COLORS) == set(presets.SYSTEMS) == set(style.MARKERS)


def test_an_inset_goes_where_fewest_points_are():
    import matplotlib.pyplot as plt

    from polyshear.paper.figures.common import emptiest_box

    fig, ax = plt.subplots()
    ax.set_xscale("log")
    ax.set_xlim(0.5, 5.0)
    ax.set_ylim(-1.0, 1.0)
    lower_left, upper_right = [0.0, 0.0, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5]
    crowded = [(0.6, -0.9), (0.7, -0.5), (0.9, -0.2)]  # all in the lower left in axes fractions
    assert emptiest_box(ax, crowded, [lower_left, upper_right]) == upper_right
    assert emptiest_box(ax, [(4.0, 0.9)], [lower_left, upper_right]) == lower_left
    plt.close(fig)
