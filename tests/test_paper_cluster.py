"""The pipeline on a dask LocalCluster with tiny real simulations: figures, cache hits, selection."""

import pytest

from polyshear.paper import catalog, make, presets
from polyshear.paper.paths import Layout

TINY = ["n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2", "field_extent=5",
        "size_bins=6", "n_blocks=4", "trade_n=150,200", "trade_dt=0.1,0.2", "trade_strain=0.2,0.3",
        "trade_tolerance=1e-6,1e-4", "trade_seeds=2", "paired_dt=0.1,0.2", "paired_tolerance=1e-6,1e-4",
        "paired_windows=3"]


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


@pytest.fixture(scope="module")
def client(cluster):
    from distributed import Client

    with Client(cluster) as c:
        yield c


def test_selected_figures_on_a_local_cluster(tmp_path, client):
    layout = Layout(tmp_path)
    settings = presets.resolve("quick", TINY)
    chosen = catalog.select(["fig1a", "fig3"])
    first = make.make(settings, chosen, layout, client=client, progress=False)
    # fig1a and fig3 need the α = 10 and bidisperse runs only
    assert first.report.count("computed", "simulate") == 2
    assert first.report.count("computed", "accumulate") == 2 and first.report.count("computed", "results") == 2
    assert {p.name for p in first.outputs} == {"fig1a.png", "fig1a.pdf", "fig3.png", "fig3.pdf"}
    assert all(p.stat().st_size > 1000 for p in first.outputs)
    second = make.make(settings, chosen, layout, client=client, progress=False)
    assert second.report.count("computed") == 0 and second.report.count("hits") == first.report.count("computed")


def test_command_line_on_an_existing_scheduler(tmp_path, cluster, capsys):
    from polyshear.paper.__main__ import main

    out = tmp_path / "out"
    argv = ["--scheduler", cluster.scheduler_address, "--figure", "fig1a", "--out", str(out), "--no-progress",
            *[a for item in TINY for a in ("--set", item)]]
    assert main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == ["cache", "fig1a.pdf", "fig1a.png"]
    assert "2 step(s) computed, 0 from cache" in capsys.readouterr().out
    assert main(argv) == 0
    assert "0 step(s) computed, 2 from cache" in capsys.readouterr().out


def test_unreachable_scheduler_is_an_input_error(tmp_path, capsys):
    from polyshear.paper.__main__ import main

    assert main(["--scheduler", "tcp://127.0.0.1:9", "--figure", "fig1a", "--out", str(tmp_path / "o")]) == 2
    assert "cannot reach dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
