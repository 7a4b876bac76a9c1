"""The trade study's paired-window step on a tiny real simulation, inline."""

import math

import numpy as np
import pytest

from polyshear.paper import make, pipeline, presets, trade
from polyshear.paper.paths import Layout

TINY = ["n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2", "field_extent=5",
        "size_bins=6", "n_blocks=4", "trade_n=150,200", "trade_strain=0.2,0.3", "paired_dt=0.1,0.2",
        "paired_tolerance=1e-8,1e-4", "paired_windows=4"]


@pytest.fixture(scope="module")
def paired(tmp_path_factory):
    layout = Layout(tmp_path_factory.mktemp("trade"))
    settings = presets.resolve("quick", TINY)
    step = trade.needs(settings)["paired alpha10"]
    report = pipeline.run([step], layout, progress=False)
    return settings, make.open_result(step, layout, report.records)


def test_paired_rows_cover_every_setting_against_the_reference(paired):
    settings, result = paired
    tab = trade.paired_table(result.data)
    names = [r["variant"] for r in tab["rows"]]
    assert names == [name for name, _ in trade.paired_variants(settings)]
    assert names[0] == "reference" and "dt=0.2" in names and "solver_tolerance=0.0001" in names
    ref = tab["rows"][0]
    assert ref["msd_change"] == 0 and ref["a2_far_change"] == 0 and ref["cost_relative"] == 1
    rows = {r["variant"]: r for r in tab["rows"]}
    # another model moves the displacements far more than a loose solve or a doubled step
    assert rows["dissipation=mean-field"]["msd_change"] > 10 * max(rows["dt=0.2"]["msd_change"],
                                                                   rows["solver_tolerance=0.0001"]["msd_change"])
    assert tab["n_windows"] == 4 and math.isfinite(tab["run_msd_error"])


@pytest.mark.parametrize("preconditioner", ["gauss-seidel", "two-level", "jacobi"])
def test_the_paired_preconditioner_rows_are_the_ones_the_preset_does_not_use(preconditioner):
    settings = presets.resolve("quick", TINY + [f"preconditioner={preconditioner}"])
    variants = dict(trade.paired_variants(settings))
    others = [p for p in ("jacobi", "two-level", "gauss-seidel") if p != preconditioner]
    rows = {name.split()[0]: (name, changes) for name, changes in variants.items() if name.startswith("preconditioner=")}
    assert sorted(rows) == sorted(f"preconditioner={other}" for other in others)
    for other in others:
        name, changes = rows[f"preconditioner={other}"]
        # at the preset's own step and tolerance, where the choice moves the truncation error
        assert changes == {"preconditioner": other, "dt": settings.dt, "solver_tolerance": settings.solver_tolerance,
                           "dissipation": "contact"}
        assert name.endswith(f"(dt={settings.dt:g}, tolerance={settings.solver_tolerance:g})")


def test_paired_section_in_the_markdown(paired):
    settings, result = paired
    tab = dict(rows=[], statistics={}, target=trade.TARGET, per_run_strain=0.2, paired={"alpha10": trade.paired_table(result.data)})
    text = trade.markdown(tab, settings)
    assert "Paired windows, alpha10: 4 windows" in text and "| dissipation=mean-field |" in text
    # a box of 150 disks is far under 8 coarse blocks per side: two-level's row is Jacobi's, and says so
    assert tab["paired"]["alpha10"]["two_level_is_jacobi"] and "two-level ran as Jacobi here" in text
    rows = {r["variant"].split()[0]: r for r in tab["paired"]["alpha10"]["rows"]}
    assert rows["preconditioner=two-level"]["solver_iterations"] == rows["preconditioner=jacobi"]["solver_iterations"]
    paper_box = result.data.copy()
    paper_box.attrs["box_length"] = 102.7  # the paper's α = 10 box: 12 blocks per side
    assert trade.paired_table(paper_box)["two_level_is_jacobi"] is False


def test_synthetic_source_has_no_paired_step():
    settings = presets.resolve("quick", [*TINY, "source=synthetic"])
    assert not [name for name in trade.needs(settings) if name.startswith("paired")]
    assert "paired bidisperse" in trade.needs(presets.resolve("quick", TINY))


def test_an_unstable_run_is_cached_reported_by_the_trade_and_stops_a_figure(tmp_path):
    from polyshear.errors import InputError
    from polyshear.paper import catalog, steps

    layout = Layout(tmp_path)
    settings = presets.resolve("quick", TINY)
    ref = steps.results(settings, "alpha10")
    bad = steps.results(settings, "alpha10", sim_changes={"dt": 8.0, "strain_rate": 1e-4})
    report = pipeline.run([ref, bad], layout, progress=False)
    result = make.open_result(bad, layout, report.records)
    assert "dt=8" in result.data.attrs["unstable"]
    row = trade._row("dt", "dt=8.0", result, make.open_result(ref, layout, report.records), 1.0, reference=False)
    assert row["unstable"] and row["msd_change"] is None and row["rstar"] is None
    again = pipeline.run([bad], layout, progress=False)
    assert again.count("computed") == 0  # the unstable outcome is cached like any result
    with pytest.raises(InputError, match="unstable"):
        make.make(presets.resolve("quick", [*TINY, "dt=8", "strain_rate=1e-4"]), catalog.select(["fig4a"]), layout, progress=False)


SYNTH = ["source=synthetic", *TINY, "trade_seeds=2", "trade_far_offset=2,3"]


def test_a_shorter_reach_bins_the_same_pairs_and_the_far_field_start_needs_no_new_pass(tmp_path):
    """The r_max knob's polar sums are the first bins of the longer reach's (the same pairs:
    only the cell size, and so the order of the adds, differs); the far_offset knob's result
    reads the same accumulation and averages the far field from another start."""
    from polyshear.paper import steps

    layout = Layout(tmp_path)
    settings = presets.resolve("quick", SYNTH)
    knobs = trade.analysis_knobs(settings)
    assert [v for v, _ in knobs["r_max"]] == [8.0, 6.0] and knobs["far_offset"][0][0] == settings.far_offset
    wanted = [step for values in knobs.values() for _, step in values]
    report = pipeline.run(wanted, layout, progress=False)
    sums = {v: steps.load_sums(step.inputs[0].data(layout))[0]["sums"]["polar"] for v, step in knobs["r_max"]}
    for v in (6.0,):
        n_r = sums[v].shape[2]
        assert n_r == round(v / settings.radial_bin) and sums[v].any()
        np.testing.assert_allclose(sums[v], sums[8.0][:, :, :n_r], rtol=1e-12, atol=1e-12)
    results = {f"{k}={v:g}": make.open_result(step, layout, report.records) for k, vs in knobs.items() for v, step in vs}
    accs = {step.inputs[0].key for _, step in knobs["far_offset"]}
    assert len(accs) == 1  # one pass over the frames for every far-field start
    ref, shifted = results["far_offset=2"].data, results["far_offset=3"].data
    assert shifted.attrs["far_offset"] == 3.0 and ref.attrs["far_offset"] == 2.0
    np.testing.assert_array_equal(shifted["size_a2"], ref["size_a2"])  # the same sums: A₂(r) unchanged
    assert np.nanmax(np.abs(shifted["a2_far"] - ref["a2_far"])) > 0  # a different average of it
    # fewer bins per far field from a later start (never more)
    assert (shifted["a2_far_bins"].values <= ref["a2_far_bins"].values).all()
    row = trade._row("far_offset", "far_offset=3", results["far_offset=3"], results["far_offset=2"],
                     trade.wall_seconds(results["far_offset=2"], trade.ANALYSIS_KINDS), reference=False,
                     kinds=trade.ANALYSIS_KINDS)
    assert row["wall_covers"] == "analysis" and row["a2_far_change"] > 0 and row["msd_change"] == 0
    # the far_offset row's steps past the simulation: the shared accumulate and its own results
    kinds = sorted(rec["kind"] for rec in results["far_offset=3"].records.values())
    assert kinds == ["accumulate", "results", "synthetic"]


@pytest.mark.parametrize("item, message", [("trade_r_max=2,8", "must exceed far_offset"),
                                           ("trade_r_max=4.5,8", "reach field_extent"),
                                           ("trade_r_max=8,40", "exceeds half the box"),
                                           ("trade_far_offset=2,8", r"must be in \[0, r_max")])
def test_bad_analysis_knob_values_are_refused(item, message):
    from polyshear.errors import InputError

    with pytest.raises(InputError, match=message):
        presets.resolve("quick", [*TINY, item])


def test_derived_reaches_keep_a_far_field():
    s = presets.resolve("quick", [*TINY, "r_max=8", "far_offset=4.5", "field_extent=3"])
    assert s.r_max_values() == (6.0, 8.0)  # 4 would leave no far field: left out
    assert presets.resolve("quick", TINY).r_max_values() == (6.0, 8.0)  # 4 < field_extent 5: left out
    assert presets.resolve("paper").r_max_values() == (20.0, 30.0, 40.0)
    assert presets.resolve("paper").far_offset_values() == (4.0, 6.0, 8.0)
