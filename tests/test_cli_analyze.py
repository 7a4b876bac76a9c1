"""``python -m polyshear analyze``: the output is never the input nor anything but a
results file, bad input is one line and exit status 2 before any work, and nothing is
left behind."""

import contextlib
import errno
import os
import stat
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from polyshear import schema
from polyshear.cli import main
from polyshear.synthetic import synthetic_trajectory

G = ["--r-max", "10", "--n-r", "5", "--n-theta", "8", "--xy-extent", "6", "--n-xy", "4", "--far-offset", "2",
     "--far-max", "10", "--radius-bins", "4", "--reference-range", "2.0-2.8", "--blocks", "2", "--no-progress"]


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    folder = tmp_path_factory.mktemp("a")
    ds = synthetic_trajectory(n=300, n_frames=5, a2=-0.01, n_sources=4, noise=0.01, first_strain=0.95, seed=4)
    ds.to_netcdf(folder / "t.nc")
    return folder / "t.nc", ds


def cli(argv, capsys):
    try:
        code = main(["analyze", *map(str, argv)])
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def snapshot(folder):
    return sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in folder.iterdir())


def one_line(code, err, word):
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err and word in err, (code, err)


def test_never_writes_over_its_input_or_a_foreign_file(traj, tmp_path, capsys):
    path = tmp_path / "t.nc"
    path.write_bytes(traj[0].read_bytes())
    other = tmp_path / "other.nc"
    other.write_bytes(traj[0].read_bytes())
    text = tmp_path / "notes.txt"
    text.write_text("keep me\n")
    (tmp_path / "link.nc").symlink_to(text)
    before = snapshot(tmp_path)
    for out, word in [(path, "is the input"), (tmp_path / "." / "t.nc", "is the input"),
                      (other, "not a polyshear results file"), (text, "not a polyshear results file"),
                      (tmp_path / "link.nc", "symbolic link")]:
        one_line(*cli([path, "--out", out, *G], capsys), word)
    assert snapshot(tmp_path) == before and text.read_text() == "keep me\n"


def test_an_existing_results_file_needs_overwrite(traj, tmp_path, capsys):
    out = tmp_path / "r.nc"
    code, err = cli([traj[0], "--out", out, *G], capsys)
    assert code == 0, err
    schema.validate(xr.open_dataset(out), "results")
    before = snapshot(tmp_path)
    one_line(*cli([traj[0], "--out", out, *G], capsys), "--overwrite")
    assert snapshot(tmp_path) == before
    code, err = cli([traj[0], "--out", out, "--overwrite", *G], capsys)
    assert code == 0 and sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"]


def test_a_fifo_or_device_node_is_never_replaced(traj, tmp_path, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    nodes = [fifo]
    with contextlib.suppress(PermissionError):  # a device node needs root
        os.mknod(tmp_path / "null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        nodes.append(tmp_path / "null")
    for node in nodes:
        one_line(*cli([traj[0], "--out", node, *G], capsys), "not a regular file")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    if len(nodes) == 2:
        assert stat.S_ISCHR(os.lstat(nodes[1]).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(n.name for n in nodes)


def test_bad_output_names_are_one_line_before_any_work(traj, tmp_path, capsys, monkeypatch):
    from polyshear.analysis import run

    def no_analysis(*a, **k):
        raise AssertionError("the analysis ran before the output was checked")

    monkeypatch.setattr(run, "analyze", no_analysis)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dir").mkdir()
    for out, word in [(tmp_path / "dir", "is a directory"), ("", "empty"), ("/proc/x.nc", "cannot create"),
                      (tmp_path / ("a" * 250 + ".nc"), "too long"), (tmp_path / "no" / "r.nc", "does not exist")]:
        one_line(*cli([traj[0], "--out", out, *G], capsys), word)
    assert [p.name for p in tmp_path.iterdir()] == ["dir"] and not any((tmp_path / "dir").iterdir())


def test_bad_options_and_unbounded_grids_are_refused(traj, tmp_path, capsys):
    out = tmp_path / "r.nc"
    for extra, word in [(["--radius-bins", "-3"], "radius bins"), (["--n-r", "10000000"], "GiB"),
                        (["--n-xy", "100000"], "GiB")]:
        one_line(*cli([traj[0], "--out", out, *G, *extra], capsys), word)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_while_writing_is_one_line_and_keeps_the_old_results(traj, tmp_path, capsys, monkeypatch):
    out = tmp_path / "r.nc"
    assert cli([traj[0], "--out", out, *G], capsys)[0] == 0
    before = snapshot(tmp_path)

    def full(self, path, *a, **k):
        with open(path, "wb") as f:
            f.write(b"\0" * 100)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", full)
    one_line(*cli([traj[0], "--out", out, "--overwrite", *G], capsys), "No space left")
    assert snapshot(tmp_path) == before


@contextlib.contextmanager
def small_tmpfs(folder, size="256k"):
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (not root?); the monkeypatched full disk covers it")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


def test_a_really_full_disk_is_one_line_and_leaves_nothing(traj, tmp_path, capsys):
    with small_tmpfs(tmp_path / "mnt") as mnt:
        filler = mnt / "filler"
        with open(filler, "wb") as f:  # leave ~8 KB: room for the temporary file, not the results
            with contextlib.suppress(OSError):
                f.write(b"\0" * (os.statvfs(mnt).f_bavail * os.statvfs(mnt).f_frsize - 8192))
        # in a child process: after a failed write the netCDF library keeps a handle on the
        # (removed) temporary file until the process ends, which would keep the mount busy
        run = subprocess.run([sys.executable, "-m", "polyshear", "analyze", str(traj[0]), "--out", str(mnt / "r.nc"),
                              *G], capture_output=True, text=True, timeout=600)
        one_line(run.returncode, run.stderr, "nothing was replaced")
        assert sorted(p.name for p in mnt.iterdir()) == ["filler"]


def test_bad_trajectories_are_one_line(traj, tmp_path, capsys):
    ds = traj[1]
    cases = {"nan_box.nc": ds.assign_attrs(box_length=np.nan), "empty.nc": ds.isel(particle=slice(0, 0))}
    for name, bad in cases.items():
        bad.to_netcdf(tmp_path / name)
    (tmp_path / "run.nc.partial").mkdir()
    before = snapshot(tmp_path)
    for name, word in [("nan_box.nc", "box_length"), ("empty.nc", "0 particle"),
                       ("run.nc.partial", "unfinished simulation"), ("run.nc", "unfinished run")]:
        one_line(*cli([tmp_path / name, "--out", tmp_path / "r.nc", *G], capsys), word)
    assert snapshot(tmp_path) == before


def test_nan_positions_never_crash_the_kernels_even_unvalidated(traj, tmp_path):
    ds = traj[1].copy(deep=True)
    ds.position.values[1, 10, 0] = np.nan
    ds.position.values[2, 11, 1] = 1e6
    ds.to_netcdf(tmp_path / "nan.nc")
    for extra in ([], ["--no-validate"]):
        run = subprocess.run([sys.executable, "-m", "polyshear", "analyze", str(tmp_path / "nan.nc"), "--out",
                              str(tmp_path / "r.nc"), *G, *extra], capture_output=True, text=True, timeout=600)
        assert run.returncode == 2, (run.returncode, run.stderr[-2000:])
        assert run.stderr.count("\n") == 1 and "position" in run.stderr, run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nan.nc"]


@pytest.mark.parametrize("extra", [[], ["--no-validate"]])
def test_flipped_bytes_in_a_compressed_chunk_are_one_line(traj, tmp_path, capsys, extra):
    path = tmp_path / "flipped.nc"
    n = traj[1].sizes["particle"]
    traj[1].to_netcdf(path, encoding={v: dict(zlib=True, complevel=1, chunksizes=(5, n, 2)) for v in ("position", "image")})
    data = bytearray(path.read_bytes())
    for k in range(len(data) // 2, len(data) // 2 + 64):  # the compressed chunks are the file's bulk
        data[k] ^= 0xFF
    path.write_bytes(bytes(data))
    one_line(*cli([path, "--out", tmp_path / "r.nc", *G, *extra], capsys), "damaged")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flipped.nc"]
