"""The run loop: schedule, the written file, and exact resume after SIGKILL at many moments."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings, strategies as st

from polyshear import dynamics, schema, simulate, trajectory
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec

# tiny and fast: 40 disks, 5 transient log samples, 21 frames of 10 steps each
SPEC = SimulationSpec(alpha=2.0, n=40, strain_rate=1e-2, strain=0.25, record_every=0.01, transient=0.05, dt=0.1)

# Runs run_simulation in a fresh interpreter and SIGKILLs it at a chosen moment:
# "<where>:<count>" kills on the count-th call of (or, for "after_rename", right after) the named operation.
DRIVER = r"""
import json, os, shutil, signal, sys
from polyshear import dynamics, packing, simulate, trajectory
from polyshear.spec import SimulationSpec

out, spec, point, every = sys.argv[1], SimulationSpec(**json.loads(sys.argv[2])), sys.argv[3], float(sys.argv[4])
where, count = point.split(":")
count, calls = int(count), [0]

def die():
    os.kill(os.getpid(), signal.SIGKILL)

def kill_on_call(fn, after=False):
    def wrapper(*args, **kwargs):
        calls[0] += 1
        if calls[0] == count and not after:
            die()
        result = fn(*args, **kwargs)
        if calls[0] == count and after:
            die()
        return result
    return wrapper

def dying_blocks(original):
    def blocks(self, *args):
        for block in original(self, *args):
            yield block
            die()  # the first block is in the open final file
    return blocks

if where == "packing":
    packing.jammed_packing = kill_on_call(packing.jammed_packing)
elif where == "advance":
    dynamics.Integrator.advance = kill_on_call(dynamics.Integrator.advance)
elif where == "before_rename":
    os.replace = kill_on_call(os.replace)
elif where == "after_rename":
    os.replace = kill_on_call(os.replace, after=True)
elif where == "before_fsync":
    os.fsync = kill_on_call(os.fsync)
elif where == "final_write":
    trajectory.PartialRun._frame_blocks = dying_blocks(trajectory.PartialRun._frame_blocks)
elif where == "cleanup":
    shutil.rmtree = kill_on_call(shutil.rmtree)
elif where == "slow":  # no kill: each advance call also sleeps count ms (the results do not change)
    import time
    fast = dynamics.Integrator.advance
    dynamics.Integrator.advance = lambda self, state, n, **kw: time.sleep(count / 1000) or fast(self, state, n, **kw)
simulate.run_simulation(spec, out, progress=False, checkpoint_every=every)
"""


def run_driver(out, spec, point, wait_for_groups=None, checkpoint_every=0.0):
    """Run DRIVER (committing every ``checkpoint_every`` s); kill it at ``point`` or once
    ``wait_for_groups`` groups of samples are on disk."""
    args = [sys.executable, "-c", DRIVER, str(out), json.dumps(spec.to_attrs()), point, str(checkpoint_every)]
    if wait_for_groups is None:
        return subprocess.run(args, capture_output=True, text=True, timeout=120)
    # kill from outside once enough samples are on disk: a moment not chosen by the code
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    partial = trajectory.PartialRun(out).dir
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        if partial.is_dir() and len(list(partial.glob("samples-*.npz"))) >= wait_for_groups:
            break
        time.sleep(0.001)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return proc


def assert_same_trajectory(path, reference):
    with xr.open_dataset(path) as a, xr.open_dataset(reference) as b:
        assert a.attrs == b.attrs
        assert set(a.variables) == set(b.variables)
        for name in b.variables:
            assert a[name].dtype == b[name].dtype, name
            assert a[name].attrs == b[name].attrs, name
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted run of SPEC."""
    return simulate.run_simulation(SPEC, tmp_path_factory.mktemp("ref") / "ref.nc", progress=False)


@given(st.integers(1, 4), st.sampled_from([1e-3, 1e-2]), st.integers(0, 4), st.integers(2, 6))
def test_schedule_logs_the_transient_then_takes_every_frame(spf_scale, rate, transient_frames, extra):
    record = 0.01 * spf_scale
    spec = SimulationSpec(n=40, strain_rate=rate, record_every=record, transient=transient_frames * record,
                          strain=(transient_frames + extra) * record, dt=0.1)
    samples = simulate.schedule(spec)
    steps = [s for s, _ in samples]
    assert steps == sorted(set(steps)) and steps[0] == 0
    frames = [(s, k) for s, k in samples if k >= 0]
    assert frames == [(spec.frame_step(k), k) for k in range(spec.n_frames)]
    transient = [s for s, k in samples if k < 0]
    assert transient == list(range(0, spec.transient_steps, spec.steps_per_frame))


def test_file_follows_the_schema_and_the_schedule(reference):
    with trajectory.open_trajectory(reference) as ds:
        schema.validate(ds, "trajectory")
        assert trajectory.spec_of(ds) == SPEC
        assert ds.sizes["frame"] == SPEC.n_frames and ds.sizes["particle"] == SPEC.n
        np.testing.assert_array_equal(ds.step.values, [SPEC.frame_step(k) for k in range(SPEC.n_frames)])
        np.testing.assert_array_equal(ds.strain.values, ds.step.values * SPEC.strain_per_step)
        assert ds.strain.values[0] == pytest.approx(SPEC.transient)
        assert ds.strain.values[-1] == pytest.approx(SPEC.strain)
        log = ds.log_strain.values
        assert log[0] == 0.0 and len(log) == 5 + SPEC.n_frames
        np.testing.assert_allclose(np.diff(log), SPEC.record_every)
        # the log's frames carry the frames' energies
        np.testing.assert_array_equal(ds.log_potential_energy.values[5:], ds.potential_energy.values)
        pos = ds.position.values
        assert np.all((0 <= pos) & (pos < ds.attrs["box_length"]))
        assert np.all(np.isfinite(ds.shear_stress.values)) and np.all(ds.potential_energy.values > 0)
        # the frames are the integrator's states: frame 3 advanced by one frame's steps gives frame 4
        # (to far better than one frame's motion: the solve's warm start is not stored in the file)
        state = dynamics.State(pos[3].copy(), ds.image.values[3].copy(), np.zeros_like(pos[3]), int(ds.step[3]))
        dynamics.Integrator(SPEC, ds.radius.values, ds.attrs["box_length"]).advance(state, SPEC.steps_per_frame)
        moved = np.abs(pos[4] - pos[3]).max()
        assert np.abs(state.positions - pos[4]).max() < 0.01 * moved
        np.testing.assert_array_equal(state.images, ds.image.values[4])
    assert sorted(p.name for p in reference.parent.iterdir()) == ["ref.nc"]


def test_sigkill_at_many_moments_then_resume_equals_uninterrupted(tmp_path, reference):
    out = tmp_path / "t.nc"
    kill_points = [
        "packing:1",  # while building the packing: only an empty partial directory exists
        "after_rename:1",  # packing stored, parameters not yet
        "before_fsync:3",  # a temporary file half way to being committed
        "advance:2",  # inside the transient
        "after_rename:3",  # a sample committed, its checkpoint not yet
        "before_rename:8",  # a checkpoint written but not renamed
        "advance:9",  # among the frames
        "final_write:1",  # in the middle of writing the finished NetCDF file
    ]
    partial = trajectory.PartialRun(out)
    left, committed = {}, []
    for point in kill_points:
        proc = run_driver(out, SPEC, point)
        assert proc.returncode == -signal.SIGKILL, (point, proc.stderr)
        assert not out.exists(), point
        left[point] = sorted(p.name for p in partial.dir.iterdir())
        checkpoint = partial.checkpoint()
        committed.append(0 if checkpoint is None else int(checkpoint["next_sample"]))
    # the kills happened where intended
    assert left["packing:1"] == [] and left["after_rename:1"] == ["packing.npz"]
    assert any(".tmp" in name for name in left["before_fsync:3"]) and "spec.json" not in left["before_fsync:3"]
    assert "final.nc" in left["final_write:1"]
    assert committed == sorted(committed) and committed[-1] == len(simulate.schedule(SPEC))  # resumed, never restarted
    proc = run_driver(out, SPEC, "cleanup:1")  # after the final rename, before removing the partial run
    assert proc.returncode == -signal.SIGKILL and out.exists() and trajectory.PartialRun(out).exists()
    assert_same_trajectory(out, reference)
    before = out.stat().st_mtime_ns
    assert simulate.run_simulation(SPEC, out, progress=False) == out  # finished: nothing to do but tidy up
    assert out.stat().st_mtime_ns == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.nc"]
    assert_same_trajectory(out, reference)


@pytest.mark.parametrize("checkpoint_every, kills", [(0.0, (1, 9, 20)), (0.12, (1, 3, 5))])
def test_sigkill_at_unplanned_moments_then_resume(tmp_path, reference, checkpoint_every, kills):
    """Kills from outside, at moments the code does not choose; with commits of one sample or of groups
    (advances slowed to 20 ms so that groups hold about six samples and groups follow the kills; a
    group stays a single sample only if a sample's other work takes 100 ms, as under a loaded machine
    the old 10 ms / 0.03 s once did). Each run's first group is one sample (loading the kernels)."""
    out = tmp_path / "t.nc"
    sizes = set()
    for groups_on_disk in kills:
        proc = run_driver(out, SPEC, "slow:20", wait_for_groups=groups_on_disk, checkpoint_every=checkpoint_every)
        assert proc.returncode == -signal.SIGKILL
        assert not out.exists()
        sizes |= {b - a + 1 for a, b, _ in trajectory.PartialRun(out).groups()}
    assert (max(sizes) > 1) == (checkpoint_every > 0)
    assert run_driver(out, SPEC, "none:0", checkpoint_every=checkpoint_every).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.nc"]
    assert_same_trajectory(out, reference)


def test_in_process_interruption_then_resume(tmp_path, reference, monkeypatch):
    out = tmp_path / "t.nc"
    original, calls = dynamics.Integrator.advance, []

    def interrupted(self, state, n, **kw):
        calls.append(n)
        if len(calls) == 12:
            raise KeyboardInterrupt
        return original(self, state, n, **kw)

    monkeypatch.setattr(dynamics.Integrator, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        simulate.run_simulation(SPEC, out, progress=False, checkpoint_every=0)
    assert not out.exists()
    partial = trajectory.PartialRun(out)
    assert int(partial.checkpoint()["next_sample"]) == 11
    # as if killed after storing a group of other bounds but before its checkpoint: must be discarded
    trajectory._save_npz(partial.dir / "samples-000011-000040.npz", {"11.step": np.int64(-1)})
    calls.clear()
    monkeypatch.setattr(dynamics.Integrator, "advance", lambda self, state, n, **kw: calls.append(n) or original(self, state, n, **kw))
    simulate.run_simulation(SPEC, out, progress=False)
    assert len(calls) == len(simulate.schedule(SPEC)) - 11  # resumed from the checkpoint, not from scratch
    assert_same_trajectory(out, reference)


def test_finished_file_is_left_alone(tmp_path, reference, capsys, monkeypatch):
    out = tmp_path / "t.nc"
    out.write_bytes(reference.read_bytes())
    stat = out.stat()
    # nothing is written, so not even the folder's writability matters (a read-only archive)
    monkeypatch.setattr(trajectory, "check_writable_folder", lambda path: pytest.fail("checked writability"))
    simulate.run_simulation(SPEC, out)
    assert "nothing to do" in capsys.readouterr().err
    assert out.stat().st_mtime_ns == stat.st_mtime_ns and out.read_bytes() == reference.read_bytes()


def test_other_parameters_are_refused_unless_overwrite(tmp_path, reference):
    out = tmp_path / "t.nc"
    out.write_bytes(reference.read_bytes())
    other = SPEC.replace(seed=1)
    with pytest.raises(InputError, match="other parameters.*seed 0 vs 1.*--overwrite"):
        simulate.run_simulation(other, out, progress=False)
    assert out.read_bytes() == reference.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.nc"]
    simulate.run_simulation(other, out, overwrite=True, progress=False)
    with trajectory.open_trajectory(out) as ds:
        assert trajectory.spec_of(ds) == other


def test_partial_run_with_other_parameters_is_refused_unless_overwrite(tmp_path, reference, monkeypatch):
    out = tmp_path / "t.nc"
    original = dynamics.Integrator.advance

    def interrupted(self, state, n, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(dynamics.Integrator, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        simulate.run_simulation(SPEC.replace(alpha=3.0), out, progress=False)
    monkeypatch.setattr(dynamics.Integrator, "advance", original)
    before = sorted(p.name for p in trajectory.PartialRun(out).dir.iterdir())
    with pytest.raises(InputError, match="partial run with other parameters.*alpha 3.0 vs 2.0"):
        simulate.run_simulation(SPEC, out, progress=False)
    assert sorted(p.name for p in trajectory.PartialRun(out).dir.iterdir()) == before
    simulate.run_simulation(SPEC, out, overwrite=True, progress=False)
    assert_same_trajectory(out, reference)


def test_unstable_run_names_dt_and_leaves_nothing(tmp_path):
    spec = SimulationSpec(alpha=2.0, n=40, strain_rate=1e-3, strain=0.2, record_every=0.05, transient=0.05, dt=50.0)
    with pytest.raises(dynamics.UnstableError, match="dt"):
        simulate.run_simulation(spec, tmp_path / "t.nc", progress=False)
    assert list(tmp_path.iterdir()) == []


def test_not_a_trajectory_is_refused_even_with_overwrite(tmp_path):
    out = tmp_path / "thesis.nc"
    out.write_text("my thesis\n")
    for overwrite in (False, True):
        with pytest.raises(InputError, match="not a polyshear trajectory"):
            simulate.run_simulation(SPEC, out, overwrite=overwrite, progress=False)
    assert out.read_text() == "my thesis\n" and sorted(p.name for p in tmp_path.iterdir()) == ["thesis.nc"]


def test_damaged_partial_run_is_reported_in_one_line(tmp_path, monkeypatch):
    out = tmp_path / "t.nc"
    original = dynamics.Integrator.advance
    calls = []

    def interrupted(self, state, n, **kw):
        calls.append(n)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return original(self, state, n, **kw)

    monkeypatch.setattr(dynamics.Integrator, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        simulate.run_simulation(SPEC, out, progress=False, checkpoint_every=0)
    monkeypatch.setattr(dynamics.Integrator, "advance", original)
    checkpoint = trajectory.PartialRun(out).dir / "checkpoint.npz"
    checkpoint.write_bytes(checkpoint.read_bytes()[:100])  # a disk fault
    with pytest.raises(InputError, match=r"checkpoint.npz is damaged .*remove .*t.nc.partial"):
        simulate.run_simulation(SPEC, out, progress=False)
    (trajectory.PartialRun(out).dir / "spec.json").write_text("{")
    with pytest.raises(InputError, match=r"spec.json is damaged"):
        simulate.run_simulation(SPEC, out, progress=False)
    simulate.run_simulation(SPEC, out, progress=False, overwrite=True)  # discards the damaged run
    with trajectory.open_trajectory(out) as ds:
        assert trajectory.spec_of(ds) == SPEC


@st.composite
def small_specs(draw):
    distribution = draw(st.sampled_from(["exponential", "bidisperse"]))
    return SimulationSpec(
        distribution=distribution, alpha=draw(st.sampled_from([2.0, 3.0])), n=draw(st.integers(30, 60)),
        phi=draw(st.sampled_from([0.88, 0.93])), strain_rate=1e-2, record_every=0.01,
        transient=draw(st.sampled_from([0.0, 0.02, 0.035])), strain=draw(st.sampled_from([0.06, 0.09])), dt=0.1,
        dissipation=draw(st.sampled_from(["contact", "mean-field"])),
        contact_law=draw(st.sampled_from(["durian", "harmonic"])), seed=draw(st.integers(0, 3)))


@settings(max_examples=8)
@given(small_specs(), st.integers(1, 12))
def test_interrupted_anywhere_then_resumed_equals_uninterrupted(tmp_path_factory, spec, stop_at):
    folder = tmp_path_factory.mktemp("any")
    reference = simulate.run_simulation(spec, folder / "ref.nc", progress=False)
    stop_at = min(stop_at, len(simulate.schedule(spec)))
    original, calls = dynamics.Integrator.advance, []

    def interrupted(self, state, n, **kw):
        calls.append(n)
        if len(calls) == stop_at:
            raise KeyboardInterrupt
        return original(self, state, n, **kw)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(dynamics.Integrator, "advance", interrupted)
        with pytest.raises(KeyboardInterrupt):
            simulate.run_simulation(spec, folder / "t.nc", progress=False, checkpoint_every=0)
    simulate.run_simulation(spec, folder / "t.nc", progress=False)
    assert_same_trajectory(folder / "t.nc", reference)
