"""The trade study's paired-window step on a tiny real simulation, inline."""

import math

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
