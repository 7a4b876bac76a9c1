"""Trajectory files: write → read round trip, lazy chunked opening, and the crash-safe partial run."""

import json

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp

from polyshear import atomic, box, schema, trajectory
from polyshear import partial as partial_module
from polyshear.errors import InputError, RunLocked
from polyshear.spec import SimulationSpec

SPEC = SimulationSpec(alpha=2.0, n=5, strain_rate=1e-2, strain=0.5, record_every=0.01, transient=0.1, dt=0.1)


@st.composite
def frames(draw):
    n_frames = draw(st.integers(1, 6))
    n = draw(st.integers(2, 7))
    floats = st.floats(0.0, 1e3, allow_nan=False, width=64, exclude_max=True)
    position = draw(hnp.arrays(np.float64, (n_frames, n, 2), elements=floats))
    image = draw(hnp.arrays(np.int64, (n_frames, n, 2), elements=st.integers(-(2**40), 2**40)))
    step = np.cumsum(draw(hnp.arrays(np.int64, n_frames, elements=st.integers(0, 10**9))))
    scalars = st.floats(-1e300, 1e300, allow_nan=False)
    energy = draw(hnp.arrays(np.float64, n_frames, elements=scalars))
    stress = draw(hnp.arrays(np.float64, n_frames, elements=scalars))
    radius = draw(hnp.arrays(np.float64, n, elements=st.floats(0.1, 10.0)))
    split = draw(st.integers(0, n_frames))
    return dict(step=step, position=position, image=image, potential_energy=energy, shear_stress=stress), radius, split


@given(frames(), st.floats(1.0, 1e4))
def test_write_read_round_trip_is_identical_and_validates(tmp_path_factory, data, box_length):
    columns, radius, split = data
    spec = SPEC.replace(n=radius.size)
    path = tmp_path_factory.mktemp("rt") / "t.nc"
    blocks = [{k: v[:split] for k, v in columns.items()}, {k: v[split:] for k, v in columns.items()}]
    log = dict(step=columns["step"][::-1].copy(), potential_energy=columns["potential_energy"],
               shear_stress=columns["shear_stress"])
    trajectory.write_trajectory(path, spec, box_length, radius, blocks, len(columns["step"]), log=log)
    # the values are arbitrary, so not those of a run: the writer is checked here, the
    # value checks of open_trajectory in test_validate.py
    with xr.open_dataset(path) as ds:
        schema.validate(ds, "trajectory")
        for name in ("step", "position", "image", "potential_energy", "shear_stress"):
            assert ds[name].dtype == columns[name].dtype
            np.testing.assert_array_equal(ds[name].values, columns[name], strict=True)
        np.testing.assert_array_equal(ds.radius.values, radius)
        assert trajectory.spec_of(ds) == spec
        assert ds.attrs["box_length"] == box_length
        strain = columns["step"] * spec.strain_per_step
        np.testing.assert_array_equal(ds.strain.values, strain)
        np.testing.assert_array_equal(ds.time.values, columns["step"] * spec.dt_used)
        np.testing.assert_array_equal(ds.le_offset.values, [box.offset(g, box_length) for g in strain])
        np.testing.assert_array_equal(ds.log_strain.values, log["step"] * spec.strain_per_step)
        np.testing.assert_array_equal(ds.log_potential_energy.values, log["potential_energy"])
        assert list(ds.spatial.values) == ["x", "y"]


def test_open_is_lazy_and_chunked_by_frame(tmp_path):
    n, n_frames = 3000, 300
    rng = np.random.default_rng(1)
    columns = dict(step=np.arange(n_frames), position=rng.random((n_frames, n, 2)),
                   image=np.zeros((n_frames, n, 2), dtype=np.int64),
                   potential_energy=np.zeros(n_frames), shear_stress=np.zeros(n_frames))
    path = tmp_path / "t.nc"
    trajectory.write_trajectory(path, SPEC.replace(n=n), 100.0, np.ones(n), [columns], n_frames)
    per_chunk = trajectory.frames_per_chunk(n, n_frames)
    assert 1 < per_chunk < n_frames  # several frames per chunk, several chunks
    with xr.open_dataset(path, chunks={}) as ds:
        assert ds.position.chunks == (tuple(per_chunk for _ in range(n_frames // per_chunk))
                                      + ((n_frames % per_chunk,) if n_frames % per_chunk else ()), (n,), (2,))
        assert not ds.image.encoding["zlib"] and not ds.position.encoding["zlib"]  # raw: docs/performance.md
        assert ds.position.attrs["long_name"] == schema.load("trajectory")["variables"]["position"]["attrs"]["long_name"]


def test_every_variable_carries_units_and_long_name(tmp_path):
    columns = dict(step=np.arange(2), position=np.zeros((2, 5, 2)), image=np.zeros((2, 5, 2), dtype=np.int64),
                   potential_energy=np.zeros(2), shear_stress=np.zeros(2))
    path = tmp_path / "t.nc"
    log = dict(step=np.arange(3), potential_energy=np.zeros(3), shear_stress=np.zeros(3))
    trajectory.write_trajectory(path, SPEC, 10.0, np.ones(5), [columns], 2, log=log)
    with xr.open_dataset(path) as ds:
        for name, var in ds.variables.items():
            assert "long_name" in var.attrs, name
            if name not in ("spatial", "particle", "frame"):
                assert var.attrs["units"] == "1", name
        for field, value in SPEC.to_attrs().items():
            assert ds.attrs[field] == value
        assert ds.attrs["polyshear_version"] and ds.attrs["schema"] == schema.schema_tag("trajectory")


def test_wrong_number_of_frames_is_refused(tmp_path):
    columns = dict(step=np.arange(2), position=np.zeros((2, 5, 2)), image=np.zeros((2, 5, 2), dtype=np.int64),
                   potential_energy=np.zeros(2), shear_stress=np.zeros(2))
    with pytest.raises(InputError, match="only 2 of 3"):
        trajectory.write_trajectory(tmp_path / "a.nc", SPEC, 10.0, np.ones(5), [columns], 3)
    with pytest.raises(InputError, match="more than the 1"):
        trajectory.write_trajectory(tmp_path / "b.nc", SPEC, 10.0, np.ones(5), [columns], 1)


def test_open_refuses_files_that_are_not_trajectories(tmp_path):
    text = tmp_path / "notes.nc"
    text.write_text("hello\n")
    with pytest.raises(InputError, match="not a readable NetCDF"):
        trajectory.open_trajectory(text)
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(other)
    with pytest.raises(InputError, match="schema"):
        trajectory.open_trajectory(other)
    with pytest.raises(InputError, match="no such"):
        trajectory.open_trajectory(tmp_path / "missing.nc")


@given(st.binary(max_size=200), st.binary(max_size=200))
def test_atomic_write_leaves_old_or_new_content(tmp_path_factory, old, new):
    path = tmp_path_factory.mktemp("aw") / "f.bin"
    atomic.atomic_write(path, lambda f: f.write(old))

    def failing(f):
        f.write(new)
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic.atomic_write(path, failing)
    assert path.read_bytes() == old
    atomic.atomic_write(path, lambda f: f.write(new))
    assert path.read_bytes() == new
    assert [p.name for p in path.parent.iterdir()] == ["f.bin"]  # no temporary files left


def test_partial_run_commits_checkpoints_and_finishes(tmp_path):
    target = tmp_path / "t.nc"
    run = trajectory.PartialRun(target)
    assert not run.exists()
    run.lock()
    radii, positions = np.ones(5), np.arange(10.0).reshape(5, 2)
    run.start(SPEC, radii, positions, 7.5)
    assert run.recorded() == (SPEC, trajectory.__version__)
    assert json.loads((run.dir / "spec.json").read_text())["spec"]["alpha"] == 2.0
    r, p, L = run.packing()
    np.testing.assert_array_equal(r, radii)
    np.testing.assert_array_equal(p, positions)
    assert L == 7.5 and run.checkpoint() is None

    def sample(i):
        s = dict(step=np.int64(10 * i), potential_energy=np.float64(i), shear_stress=np.float64(-i))
        if i:  # sample 0 is a transient log sample, the others are frames
            s.update(position=positions + i, image=np.full((5, 2), i, dtype=np.int64))
        return s

    for group in ([0], [1, 2, 3], [4]):  # groups of any size
        run.commit({i: sample(i) for i in group}, dict(positions=positions + group[-1], step=np.int64(group[-1])))
        assert int(run.checkpoint()["next_sample"]) == group[-1] + 1
    assert [(a, b) for a, b, _ in run.groups()] == [(0, 0), (1, 3), (4, 4)]
    np.testing.assert_array_equal(run.checkpoint()["positions"], positions + 4)
    assert run.samples([3, 0], ["step"]) == [dict(step=30), dict(step=0)]
    with pytest.raises(InputError, match="consecutive"):
        run.commit({5: sample(5), 7: sample(7)}, {})
    assert run.is_ours()
    run.finish(SPEC, [1, 2, 3, 4], [0, 1, 2, 3, 4])
    assert not run.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["t.nc"]
    with xr.open_dataset(target) as ds:  # made-up values, not a run's (see test_validate.py)
        np.testing.assert_array_equal(ds.step.values, [10, 20, 30, 40])
        np.testing.assert_array_equal(ds.position.values, [positions + i for i in (1, 2, 3, 4)])
        np.testing.assert_array_equal(ds.image.values[:, 0, 0], [1, 2, 3, 4])
        np.testing.assert_array_equal(ds.log_potential_energy.values, [0.0, 1.0, 2.0, 3.0, 4.0])


@st.composite
def group_splits(draw):
    """Consecutive groups over 1-8 samples (their sizes), and which are handed to the background thread."""
    sizes = draw(st.lists(st.integers(1, 3), min_size=1, max_size=4))
    return sizes, draw(st.lists(st.booleans(), min_size=len(sizes), max_size=len(sizes)))


@given(group_splits())
def test_background_commits_store_what_synchronous_ones_do(tmp_path_factory, split):
    sizes, background = split
    positions = np.arange(10.0).reshape(5, 2)

    def sample(i):
        return dict(step=np.int64(10 * i), potential_energy=np.float64(i), shear_stress=np.float64(-i),
                    position=positions + i, image=np.full((5, 2), i, dtype=np.int64))

    stored = []
    for handed_off in (background, [False] * len(sizes)):
        run = trajectory.PartialRun(tmp_path_factory.mktemp("bg") / "t.nc")
        run.lock()
        run.start(SPEC, np.ones(5), positions, 7.5)
        run.start_writer(SPEC, sum(sizes))
        state, first = positions.copy(), 0
        for size, wait in zip(sizes, handed_off):
            group = range(first, first + size)
            run.commit({i: sample(i) for i in group}, dict(positions=state, step=np.int64(group[-1])), wait=not wait)
            state += 100.0  # the run moves on in place: the checkpoint holds the state at the hand-off
            first += size
        run.wait()
        np.testing.assert_array_equal(run.checkpoint()["positions"], state - 100.0)
        assert int(run.checkpoint()["next_sample"]) == first
        stored.append(run.samples(range(first)))
        run.finish(SPEC, list(range(first)), list(range(first)))
        with xr.open_dataset(run.target) as ds:
            stored.append(ds.load())
    assert all(a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
               for a, b in zip(stored[0], stored[2]))
    assert stored[1].identical(stored[3].assign_attrs(stored[1].attrs))


def test_a_background_commit_error_is_raised_by_the_next_call(tmp_path, monkeypatch):
    run = trajectory.PartialRun(tmp_path / "t.nc")
    run.lock()
    run.start(SPEC, np.ones(5), np.zeros((5, 2)), 7.5)
    scalars = lambda i: dict(step=np.int64(i), potential_energy=np.float64(i), shear_stress=np.float64(i))  # noqa: E731
    run.commit({0: scalars(0)}, dict(step=np.int64(0)), wait=False)
    run.wait()

    def full_disk(path, arrays):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(partial_module, "_save_npz", full_disk)
    run.commit({1: scalars(1)}, dict(step=np.int64(1)), wait=False)  # returns before the error
    with pytest.raises(OSError, match="No space"):
        run.commit({2: scalars(2)}, dict(step=np.int64(2)), wait=False)
    monkeypatch.undo()
    run.wait()  # the error was raised once; nothing is in flight
    assert int(run.checkpoint()["next_sample"]) == 1  # what was committed stays the record
    run.unlock()


def test_a_ctrl_c_while_waiting_for_a_hung_commit_leaves_with_the_lock_held(tmp_path, monkeypatch):
    import signal
    import threading

    run = trajectory.PartialRun(tmp_path / "t.nc")
    run.lock()
    run.start(SPEC, np.ones(5), np.zeros((5, 2)), 7.5)
    disk, original = threading.Event(), partial_module._save_npz
    monkeypatch.setattr(partial_module, "_save_npz", lambda path, arrays: disk.wait(30) and original(path, arrays))
    run.commit({0: dict(step=np.int64(0))}, dict(step=np.int64(0)), wait=False)  # the disk hangs
    threading.Timer(0.3, signal.pthread_kill, (threading.main_thread().ident, signal.SIGINT)).start()
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # whatever an earlier import set
    try:
        with pytest.raises(KeyboardInterrupt):
            run.unlock()
    finally:
        signal.signal(signal.SIGINT, previous)
    with pytest.raises(RunLocked):  # nobody else may write the folder meanwhile
        trajectory.PartialRun(tmp_path / "t.nc").lock()
    disk.set()  # the disk comes back: the commit completes, then the lock can go
    run.unlock()
    assert int(run.checkpoint()["next_sample"]) == 1


def test_the_writer_holds_xarrays_hdf5_lock(tmp_path):
    """A run writes its file from a background thread: its HDF5 calls wait while xarray reads."""
    import threading

    from xarray.backends.locks import HDF5_LOCK

    writer = trajectory.TrajectoryWriter(tmp_path / "t.nc", SPEC, 7.5, np.ones(5), 1)
    block = dict(step=np.array([0]), position=np.zeros((1, 5, 2)), image=np.zeros((1, 5, 2), dtype=np.int64),
                 potential_energy=np.zeros(1), shear_stress=np.zeros(1),
                 **{k: np.zeros(1) for k in trajectory.POWER_KEYS})
    done = threading.Event()
    with HDF5_LOCK:  # as xarray holds it while reading a file
        thread = threading.Thread(target=lambda: (writer.add(block), done.set()))
        thread.start()
        assert not done.wait(0.5)
    thread.join(10)
    assert done.is_set() and writer.written == 1
    writer.abort()


def test_groups_after_the_checkpoint_are_discarded(tmp_path):
    run = trajectory.PartialRun(tmp_path / "t.nc")
    run.lock()
    run.start(SPEC, np.ones(5), np.zeros((5, 2)), 7.5)
    scalars = lambda i: dict(step=np.int64(i), potential_energy=np.float64(i), shear_stress=np.float64(i))  # noqa: E731
    run.commit({0: scalars(0), 1: scalars(1)}, dict(step=np.int64(1)))
    # a kill after storing a group but before its checkpoint
    trajectory._save_npz(run.dir / "samples-000002-000006.npz", {"2.step": np.int64(-1)})
    run.discard_uncommitted(int(run.checkpoint()["next_sample"]))
    assert [(a, b) for a, b, _ in run.groups()] == [(0, 1)]
    with pytest.raises(InputError, match="lacks sample 2"):
        run.samples([2], ["step"])
    run.remove()


def test_partial_run_lock_is_exclusive(tmp_path):
    first, second = trajectory.PartialRun(tmp_path / "t.nc"), trajectory.PartialRun(tmp_path / "t.nc")
    first.lock()
    with pytest.raises(InputError, match="another process"):
        second.lock()
    first.unlock()
    second.lock()
    second.remove()


def test_foreign_entries_make_a_partial_directory_not_ours(tmp_path):
    run = trajectory.PartialRun(tmp_path / "t.nc")
    run.dir.mkdir()
    assert run.is_ours()  # empty: a kill right after mkdir
    (run.dir / "thesis.tex").write_text("x")
    assert not run.is_ours()


def test_writable_folder_check(tmp_path):
    assert trajectory.check_writable_folder(tmp_path / "a.nc") == tmp_path / "a.nc"
    assert list(tmp_path.iterdir()) == []  # the probe is gone
    with pytest.raises(InputError, match="does not exist"):
        trajectory.check_writable_folder(tmp_path / "missing" / "a.nc")
    with pytest.raises(InputError, match="is a directory"):
        trajectory.check_writable_folder(tmp_path)
    with pytest.raises(InputError, match="not writable"):
        trajectory.check_writable_folder("/sys/a.nc")  # refuses even root
