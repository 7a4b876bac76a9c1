"""``python -m polyshear simulate``: defaults, a real run, and every kind of bad input.

Bad input must give one line naming the problem, exit status 2, no traceback, and
leave the folder exactly as it was.
"""

import os
import subprocess
import sys

import pytest

from polyshear import partial as partial_module
from polyshear import simulate, trajectory
from polyshear.cli import build_parser, main
from polyshear.spec import SimulationSpec

TINY = ["--alpha", "2", "--n", "40", "--rate", "1e-2", "--strain", "0.08", "--record-every", "0.01",
        "--transient", "0.02"]


def cli(argv, capsys):
    try:
        code = main(["simulate", *argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def listing(folder):
    return sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in folder.iterdir())


def test_defaults_are_the_papers():
    args = build_parser().parse_args(["simulate"])
    spec = SimulationSpec(**{field: getattr(args, field) for _, field, _, _ in simulate._FLAGS})
    assert spec == SimulationSpec()
    assert not args.overwrite and str(args.out) == "trajectory.nc"


def test_a_run_writes_a_valid_file_with_progress_then_does_nothing(tmp_path, capsys):
    out = tmp_path / "t.nc"
    code, err = cli([*TINY, "--out", str(out), "--dissipation", "mean-field", "--contact-law", "harmonic",
                     "--seed", "3"], capsys)
    assert code == 0, err
    assert "strain 0.080/0.080" in err and "wrote" in err  # the progress bar counts strain
    with trajectory.open_trajectory(out) as ds:
        assert ds.attrs["seed"] == 3 and ds.attrs["dissipation"] == "mean-field" and ds.attrs["alpha"] == 2.0
        assert ds.sizes["frame"] == 7
    before = listing(tmp_path)
    code, err = cli([*TINY, "--out", str(out), "--dissipation", "mean-field", "--contact-law", "harmonic",
                     "--seed", "3"], capsys)
    assert code == 0 and "nothing to do" in err and listing(tmp_path) == before


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("done") / "done.nc"
    assert main(["simulate", *TINY, "--out", str(out), "--quiet"]) == 0
    return out


def read_only_folder(tmp_path):
    """A folder where creating a file fails, also for root (chmod does not stop root)."""
    if os.geteuid() != 0:
        folder = tmp_path / "ro"
        folder.mkdir(mode=0o555)
        return folder
    return "/sys"


BAD = [
    (["--alpha", "0.5"], "alpha"), (["--alpha", "nan"], "alpha"),
    (["--phi", "0"], "phi"), (["--phi", "1"], "phi"), (["--phi", "-0.2"], "phi"), (["--phi", "1.5"], "phi"),
    (["--phi", "nan"], "phi"), (["--phi", "inf"], "phi"),
    (["--n", "1"], "n must"), (["--n", "0"], "n must"), (["--n", "2.5"], "--n"), (["--n", "nan"], "--n"),
    (["--dt", "0"], "dt"), (["--dt", "-0.1"], "dt"), (["--dt", "nan"], "dt"),
    (["--rate", "0"], "strain_rate"), (["--rate=-1e-4"], "strain_rate"), (["--rate", "-0.001"], "strain_rate"), (["--rate", "nan"], "strain_rate"),
    (["--strain", "0.2"], "strain must exceed"), (["--strain", "0.1"], "strain must exceed"),
    (["--strain", "nan"], "strain"), (["--transient", "nan"], "transient"), (["--transient", "-1"], "transient"),
    (["--record-every", "0"], "record_every"), (["--record-every", "nan"], "record_every"),
    (["--background-drag", "nan"], "background_drag"), (["--background-drag", "0"], "background_drag"),
    (["--solver-tolerance", "nan"], "solver_tolerance"), (["--solver-tolerance", "2"], "solver_tolerance"),
    (["--seed", "-1"], "seed"), (["--seed", "nan"], "--seed"),
    (["--dissipation", "viscous"], "--dissipation"), (["--contact-law", "hertz"], "--contact-law"),
    (["--distribution", "gaussian"], "--distribution"), (["--preconditioner", "multigrid"], "--preconditioner"), (["--alpah", "3"], "unrecognized"),
    (["--checkpoint-every", "nan"], "checkpoint_every"), (["--checkpoint-every=-1"], "checkpoint_every"),
    (["--seed", "18446744073709551616"], "seed must be an integer in [0, 2**63)"), (["--seed", str(2**63)], "2**63"),
    (["--n", "2"], "too small for the largest disks"), (["--n", "10"], "too small for the largest disks"),
]


@pytest.mark.parametrize("argv, word", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_parameters(argv, word, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(simulate, "_physics", lambda: pytest.fail("simulation work before validation"))
    code, err = cli([*argv, "--out", str(tmp_path / "t.nc")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err and word in err, err
    assert list(tmp_path.iterdir()) == []


def test_bad_output_paths(tmp_path, capsys, monkeypatch, finished):
    monkeypatch.setattr(simulate, "_physics", lambda: pytest.fail("simulation work before validation"))
    text = tmp_path / "notes.nc"
    text.write_text("not a trajectory\n")
    other = tmp_path / "other.nc"
    other.write_bytes(finished.read_bytes())
    (tmp_path / "folder.nc").mkdir()
    cases = [
        (tmp_path / "missing" / "t.nc", "does not exist"),
        (f"{read_only_folder(tmp_path)}/t.nc", "not writable"),
        ("/proc/polyshear-test.nc", "not writable"),
        (text, "not a polyshear trajectory"),
        (other, "other parameters (file vs asked: seed 0 vs 5)"),
        (tmp_path / "folder.nc", "is a directory"),
    ]
    for out, word in cases:
        before = listing(tmp_path)
        code, err = cli([*TINY, "--seed", "5", "--out", str(out)], capsys)
        assert code == 2, (out, err)
        assert err.count("\n") == 1 and "Traceback" not in err and word in err, err
        assert listing(tmp_path) == before, out


def test_refusal_of_other_parameters_names_overwrite_and_overwrite_replaces(tmp_path, capsys, finished):
    out = tmp_path / "t.nc"
    out.write_bytes(finished.read_bytes())
    code, err = cli([*TINY, "--phi", "0.9", "--out", str(out)], capsys)
    assert code == 2 and "phi 0.93 vs 0.9" in err and "--overwrite" in err
    code, err = cli([*TINY, "--phi", "0.9", "--out", str(out), "--overwrite", "--quiet"], capsys)
    assert code == 0 and err == ""
    with trajectory.open_trajectory(out) as ds:
        assert ds.attrs["phi"] == 0.9


@pytest.mark.parametrize("argv, word", [
    (["--phi", "nan"], "phi must be finite (got nan)"),
    (["--dissipation", "viscous"], "invalid choice: 'viscous'"),
    (["--out", "/sys/t.nc"], "not writable"),
])
def test_real_command_line_bad_input(argv, word, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "polyshear", "simulate", *argv], capture_output=True, text=True,
                          cwd=tmp_path, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr and word in proc.stderr, proc.stderr
    assert proc.stdout == "" and list(tmp_path.iterdir()) == []


def test_a_full_disk_is_one_line_and_the_run_resumes(tmp_path, capsys, monkeypatch, finished):
    out = tmp_path / "t.nc"
    original, calls = partial_module._save_npz, []

    def full_disk(path, arrays):
        calls.append(path)
        if len(calls) == 6:
            raise OSError(28, "No space left on device")
        return original(path, arrays)

    monkeypatch.setattr(partial_module, "_save_npz", full_disk)
    code, err = cli([*TINY, "--out", str(out), "--quiet", "--checkpoint-every", "0"], capsys)
    assert code == 1 and err.count("\n") == 1 and "No space left" in err and "resume" in err, err
    monkeypatch.setattr(partial_module, "_save_npz", original)
    code, err = cli([*TINY, "--out", str(out), "--quiet"], capsys)
    assert code == 0
    with trajectory.open_trajectory(out) as a, trajectory.open_trajectory(finished) as b:
        assert a.identical(b.load().assign_attrs(a.attrs)) and a.attrs == b.attrs


def test_an_unstable_step_is_one_line_naming_dt_and_leaves_nothing(tmp_path, capsys):
    argv = ["--alpha", "2", "--n", "40", "--rate", "1e-3", "--strain", "0.2", "--record-every", "0.05",
            "--transient", "0.05", "--dt", "50", "--quiet", "--out", str(tmp_path / "t.nc")]
    code, err = cli(argv, capsys)
    assert code == 2 and err.count("\n") == 1 and "dt=50" in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_during_the_final_write_is_one_line_and_the_run_finishes_later(tmp_path, capsys, monkeypatch,
                                                                                   finished):
    out = tmp_path / "t.nc"
    original = trajectory.TrajectoryWriter.close

    def full_disk(self, log):  # the file was written as the run went (or is begun by write_trajectory)
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(trajectory.TrajectoryWriter, "close", full_disk)
    code, err = cli([*TINY, "--out", str(out), "--quiet"], capsys)
    assert code == 2 and err.count("\n") == 1 and "HDF error" in err and "rerun the same command" in err, err
    partial = trajectory.PartialRun(out)
    assert not out.exists() and partial.has_spec() and not (partial.dir / "final.nc").exists()
    monkeypatch.setattr(trajectory.TrajectoryWriter, "close", original)
    monkeypatch.setattr(trajectory.PartialRun, "start", lambda *a: pytest.fail("the run started afresh"))
    code, err = cli([*TINY, "--out", str(out), "--quiet"], capsys)
    assert code == 0 and not partial.exists()
    with trajectory.open_trajectory(out) as a, trajectory.open_trajectory(finished) as b:
        assert a.identical(b.load().assign_attrs(a.attrs))


@pytest.mark.parametrize("left", [[], ["packing.npz"], ["checkpoint.npz", "samples-000000-000003.npz"]])
def test_a_leftover_partial_folder_without_spec_is_cleaned_on_rerun(tmp_path, capsys, finished, left):
    out = tmp_path / "done.nc"
    out.write_bytes(finished.read_bytes())
    partial = trajectory.PartialRun(out)
    partial.dir.mkdir()  # what a kill during the removal of the finished run's folder leaves
    for name in left:
        (partial.dir / name).write_bytes(b"x")
    code, err = cli([*TINY, "--out", str(out)], capsys)
    assert code == 0 and "nothing to do" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["done.nc"]


def test_a_leftover_locked_by_another_process_is_left_alone(tmp_path, capsys, finished):
    out = tmp_path / "done.nc"
    out.write_bytes(finished.read_bytes())
    other = trajectory.PartialRun(out)
    other.lock()
    try:
        assert cli([*TINY, "--out", str(out)], capsys)[0] == 0
        assert other.exists()
    finally:
        other.remove()


def test_ctrl_c_during_start_up_is_one_line_and_status_130(tmp_path):
    import signal
    import time

    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import runpy, locale, polyshear"], check=True, cwd=tmp_path)
    # the interpreter's start-up and the package's own import (runpy imports it before
    # __main__ runs): no program can catch a signal there, and on a loaded machine it takes
    # longer than the 0.2 s of margin below
    python = time.perf_counter() - t0
    # (a later Ctrl-C may land after the run finished: the next test)
    for delay in (python + 0.2, python + 1.0):
        proc = subprocess.Popen([sys.executable, "-m", "polyshear", "simulate", *TINY, "--quiet", "--out",
                                 str(tmp_path / "t.nc")],
                                stderr=subprocess.PIPE, text=True, cwd=tmp_path)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=120)[1]
        assert proc.returncode == 130 and "Traceback" not in err and err.strip().count("\n") <= 1, (delay, err)
        assert "interrupted" in err


def test_ctrl_c_as_the_run_finishes_reports_the_finished_run(tmp_path):
    """A Ctrl-C once the finished file is in place (the partial folder being removed, or the
    interpreter tearing down) is not an interruption: status 0, the file complete, no
    partial folder left, never a death by the signal (status -2) or a traceback."""
    import signal
    import time

    codes = []
    for trial, extra in enumerate((0.0, 0.005, 0.05, 0.2)):  # the rename and clean-up, then the teardown
        out = tmp_path / f"t{trial}.nc"
        proc = subprocess.Popen([sys.executable, "-m", "polyshear", "simulate", *TINY, "--quiet", "--out", str(out)],
                                stderr=subprocess.PIPE, text=True, cwd=tmp_path)
        while not out.exists() and proc.poll() is None:
            time.sleep(0.001)
        time.sleep(extra)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=120)[1]
        codes.append(proc.returncode)
        assert proc.returncode == 0, (extra, proc.returncode, err)
        assert "Traceback" not in err and "interrupted" not in err, (extra, err)
        assert not trajectory.PartialRun(out).exists(), extra
        with trajectory.open_trajectory(out) as ds:
            assert ds.sizes["frame"] == SimulationSpec(alpha=2, n=40, strain_rate=1e-2, strain=0.08, record_every=0.01,
                                                       transient=0.02).n_frames
