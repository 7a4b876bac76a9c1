"""The whole pipeline on a dask LocalCluster, tiny systems: figures, cache hits, selection."""

import pytest

from polyshear.paper import make, pipeline, presets, scenes
from polyshear.paper.paths import Layout

TINY = ["n=60", "strain=0.25", "strain_rate=1e-2", "transient=0.1", "r_max=5", "far_offset=2",
        "trade_n=40,60", "trade_dt=0.1,0.2", "trade_strain=0.2,0.25", "trade_tolerance=1e-6,1e-4", "trade_seeds=2"]


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


def test_selected_figures_on_a_local_cluster(tmp_path, client):
    layout = Layout(tmp_path)
    settings = presets.resolve("quick", TINY)
    chosen = scenes.select(["fig1a"])
    first = make.make(settings, chosen, layout, client=client, progress=False)
    assert first.report.count("computed", "simulate") == 1  # fig1a needs only the α = 10 run
    assert {p.name for p in first.outputs} == {"fig1a.png", "fig1a.pdf"}
    assert all(p.stat().st_size > 1000 for p in first.outputs)
    second = make.make(settings, chosen, layout, client=client, progress=False)
    assert second.report.count("computed") == 0 and second.report.count("hits") == first.report.count("computed")
