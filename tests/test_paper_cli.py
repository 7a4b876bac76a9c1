"""``python -m polyshear.paper`` on bad input: one line, exit status 2, nothing written."""

import subprocess
import sys

import pytest

from polyshear.paper.__main__ import main


def status(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own errors
        return exc.code


@pytest.mark.parametrize("argv, needle", [
    (["--figure", "fig9"], "unknown figure 'fig9'"),
    (["--preset", "fast"], "unknown preset 'fast'"),
    (["--set", "nope=1"], "--set nope: unknown key"),
    (["--set", "n=many"], "--set n='many': expected int"),
    (["--set", "phi=1.5"], "phi must lie strictly between 0 and 1"),
    (["--set", "dt"], "expected key=value"),
    (["--bogus"], "unrecognized arguments"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert status([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not out.exists()


def test_unwritable_out(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--out", str(blocker / "sub"), "--figure", "fig1a"]) == 2
    err = capsys.readouterr().err
    assert "not writable" in err or "not a folder" in err
    assert err.count("\n") == 1 and blocker.read_text() == "x"
    assert main(["--out", str(blocker), "--figure", "fig1a"]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_argparse_errors_exit_2_in_a_subprocess(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "polyshear.paper", "--bogus", "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and not (tmp_path / "o").exists()


def test_list_prints_requirements_without_writing(tmp_path, capsys):
    assert main(["--list", "--figure", "fig1a", "--out", str(tmp_path / "o")]) == 0
    text = capsys.readouterr().out
    assert "fig1a" in text and "simulate alpha10" in text and not (tmp_path / "o").exists()
