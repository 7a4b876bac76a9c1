"""Soak: the paper pipeline on a LocalCluster whose workers are killed (SIGKILL) at random
moments, several times: the run completes, numbers.json is identical to an undisturbed
run's, and no temporary file or unfinished simulation is left."""

import json
import os
import random
import signal
import threading
import time

import pytest

from polyshear import atomic
from polyshear.paper import catalog, make, presets
from polyshear.paper.paths import Layout

TINY = ["n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2", "field_extent=5",
        "size_bins=6", "n_blocks=4", "dissipation=mean-field"]
KILLS = 4


class Killer(threading.Thread):
    """Kills a random worker process at random moments (seeded), ``KILLS`` times."""

    def __init__(self, client, seed=2026):
        super().__init__(daemon=True)
        self.client, self.rng, self.done, self.kills = client, random.Random(seed), threading.Event(), []

    def run(self):
        # waits short against the run (~10 s on a fast machine), so that most kills land in it
        while len(self.kills) < KILLS and not self.done.wait(self.rng.uniform(0.5, 2.5)):
            try:
                pids = sorted(self.client.run(os.getpid, on_error="ignore").values())
            except Exception:  # noqa: BLE001  (workers restarting: try again later)
                continue
            if pids:
                pid = self.rng.choice(pids)
                os.kill(pid, signal.SIGKILL)
                self.kills.append((time.monotonic(), pid))


# the seeds=3 case hung before the local cluster replaced nannies that gave up
# (polyshear.paper.scheduler.WorkerKeeper); its record since: docs/reliability.md. It runs
# only when asked for: the suite's time budget, and a hang would stall the whole suite
ENSEMBLE_SOAK = pytest.mark.skipif(not os.environ.get("POLYSHEAR_SOAK_ENSEMBLE"),
                                   reason="set POLYSHEAR_SOAK_ENSEMBLE=1 to run the seeds=3 soak")


@pytest.mark.slow
@pytest.mark.parametrize("extra", [[], pytest.param(["seeds=3"], marks=ENSEMBLE_SOAK)], ids=["one-run", "seeds=3"])
def test_worker_kills_change_nothing(tmp_path, extra):
    """With ``seeds=3`` every system is an ensemble of three simulations pooled with
    between-run errors: the kills land in the middle of those simulations too."""
    import dask
    from distributed import Client, LocalCluster

    settings = presets.resolve("quick", TINY + extra)
    chosen = catalog.select(["numbers"])
    calm = Layout(tmp_path / "calm")
    make.make(settings, chosen, calm, progress=False)  # the undisturbed run (inline)

    soak = Layout(tmp_path / "soak")
    with dask.config.set({"distributed.scheduler.allowed-failures": 2 * KILLS}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        killer = Killer(client)
        killer.start()
        make.make(settings, chosen, soak, client=client, progress=False)
        finished = time.monotonic()
        killer.done.set()
        killer.join()
    during = [t for t, _ in killer.kills if t < finished]
    assert len(during) >= 3, killer.kills  # the workers were killed while the run went on
    assert soak.numbers_json.read_bytes() == calm.numbers_json.read_bytes()
    if extra:
        doc = json.loads(soak.numbers_json.read_text())
        assert all(e["n_runs"] == 3 for e in doc["systems"].values())
    assert atomic.stale_temporaries(soak.out) == []
    assert not list(soak.out.rglob("*.partial"))
