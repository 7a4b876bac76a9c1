"""The paper pipeline under damage: truncated cache entries, a killed run's temporary files."""

import fcntl
import os

import pytest

from polyshear.paper import catalog, make, pipeline, presets, steps
from polyshear.paper.paths import Layout

SYNTH = ["source=synthetic", "n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2",
         "field_extent=5", "size_bins=6", "n_blocks=4"]


@pytest.fixture
def settings():
    return presets.resolve("quick", SYNTH)


def fig1a_entries(settings, layout):
    plan = make.plan(catalog.select(["fig1a"]), settings)
    return pipeline.closure(list(plan["fig1a"].values()))


@pytest.mark.parametrize("damage", ["truncated data", "truncated record", "empty data"])
def test_a_damaged_entry_is_recomputed_and_reported(tmp_path, settings, capsys, damage):
    layout = Layout(tmp_path)
    make.make(settings, catalog.select(["fig1a"]), layout, progress=False)
    synth, snap = fig1a_entries(settings, layout)
    target = snap.record(layout) if damage == "truncated record" else snap.data(layout)
    good = target.read_bytes()
    target.write_bytes(b"" if damage == "empty data" else good[: len(good) // 2])
    capsys.readouterr()
    report = make.make(settings, catalog.select(["fig1a"]), layout, progress=False).report
    err = capsys.readouterr().err.strip().splitlines()
    assert [s.kind for s in report.computed] == ["snapshot"] and report.count("hits") == 1
    assert len(err) == 1 and "damaged cache entry" in err[0] and snap.key in err[0], err
    assert steps.unstable_reason(snap.data(layout)) == ""  # readable again
    assert make.make(settings, catalog.select(["fig1a"]), layout, progress=False).report.count("computed") == 0


STALE = [".fig1a.pdf.k3j_x9ab.tmp.pdf", ".numbers.json.0a1b2c3d.tmp.json", "cache/snapshot/.abc.nc.zz99yy88.tmp.nc"]
KEEP = ["notes.tmp.txt", ".fig1a.pdf.tmp.pdf", "cache/snapshot/abc.nc.partial"]


def plant(out):
    for name in STALE + KEEP:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text("x")


def test_a_killed_runs_temporary_files_are_removed(tmp_path, settings, capsys):
    layout = Layout(tmp_path)
    plant(tmp_path)
    make.make(settings, catalog.select(["fig1a"]), layout, progress=False)
    assert not any((tmp_path / n).exists() for n in STALE) and all((tmp_path / n).exists() for n in KEEP)
    assert "removed 3 temporary file(s)" in capsys.readouterr().err


def test_another_runs_temporary_files_are_left_alone(tmp_path, settings):
    layout = Layout(tmp_path)
    plant(tmp_path)
    layout.lock.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(layout.lock, os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)  # a concurrent run of the same folder
        make.make(settings, catalog.select(["fig1a"]), layout, progress=False)
        assert all((tmp_path / n).exists() for n in STALE + KEEP)
    finally:
        os.close(fd)


def test_a_simulate_step_whose_run_is_held_elsewhere_waits_for_it(tmp_path, monkeypatch):
    """dask may run a task again on another worker while a thread it cancelled goes on: the
    second simulate step must wait for the first's lock and then find the run (here: resume
    it), not fail with "another process is writing" (seen in the seeds=3 worker-kill soak)."""
    import dataclasses
    import threading
    import time

    from polyshear import trajectory
    from polyshear.spec import SimulationSpec

    monkeypatch.setattr(steps, "LOCK_POLL_SECONDS", 0.1)
    spec = SimulationSpec(alpha=2, n=40, strain_rate=1e-2, strain=0.08, record_every=0.01, transient=0.02)
    out = tmp_path / "run.nc"
    holder = trajectory.PartialRun(out)
    holder.lock()  # the "other worker"
    done, failed = [], []

    def step():
        try:
            done.append(steps.simulate(dataclasses.asdict(spec), [], out))
        except Exception as exc:  # noqa: BLE001 - the test reports whatever escaped
            failed.append(exc)

    thread = threading.Thread(target=step)
    thread.start()
    time.sleep(1.0)
    assert thread.is_alive() and not failed, failed  # waiting, not refused
    holder.unlock()
    thread.join(timeout=120)
    assert not failed and done, failed
    with trajectory.open_trajectory(out) as ds:
        assert ds.sizes["frame"] == spec.n_frames
    assert not trajectory.PartialRun(out).exists()
