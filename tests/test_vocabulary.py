"""One vocabulary: the ``polyshear`` command, its flags, and analyze's keywords."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from polyshear import cli
from polyshear.analysis import AnalysisOptions, FieldGrid, analyze
from polyshear.errors import InputError
from polyshear.synthetic import synthetic_trajectory
from polyshear.version import __version__

COMMANDS = ("simulate", "analyze", "export", "paper")


@pytest.mark.parametrize("argv", [[], *([c] for c in COMMANDS)])
def test_version_on_every_command(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main([*argv, "--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"polyshear {__version__}"


@pytest.mark.parametrize("command", COMMANDS)
def test_usage_says_polyshear_and_one_progress_flag(command):
    parser = cli.build_parser()
    sub = parser._subparsers._group_actions[0].choices[command]
    text = sub.format_help()
    assert text.startswith(f"usage: polyshear {command}")
    assert "--no-progress" in text and "--quiet" not in text  # the alias works but is not shown
    assert sub.parse_args(["--quiet"] + (["t.nc", "--out", "o", "--format", "gsd"] if command == "export" else
                                          ["t.nc", "--out", "o"] if command == "analyze" else [])).no_progress


def test_top_level_help_describes_the_package():
    text = cli.build_parser().format_help()
    assert text.startswith("usage: polyshear") and "polydisperse" in text and "polyshear simulate" in text


def test_strain_rate_and_its_alias():
    sub = cli.build_parser()._subparsers._group_actions[0].choices["simulate"]
    assert sub.parse_args(["--strain-rate", "1e-3"]).strain_rate == sub.parse_args(["--rate", "1e-3"]).strain_rate == 1e-3


def test_paper_is_a_subcommand(capsys):
    assert cli.main(["paper", "--figure", "no-such-figure"]) == 2
    assert capsys.readouterr().err.startswith("polyshear paper: error:")


def test_console_script_is_declared():
    text = (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text()
    assert 'polyshear = "polyshear.cli:main"' in text


@pytest.fixture(scope="module")
def small():
    return synthetic_trajectory(n=300, n_frames=13, a2=-0.01, n_sources=4, noise=0.01, seed=4)


def test_analyze_takes_the_command_line_names(small):
    by_options = analyze(small, AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6),
                                                reference_ranges=((1.5, 5.0),), n_blocks=3, chunk_windows=4,
                                                far_offset=2.0, far_max=8.0))
    by_names = analyze(small, r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6, reference_range=[(1.5, 5.0)],
                       blocks=3, chunk=4, far_offset=2.0, far_max=8.0)
    np.testing.assert_array_equal(by_options["msd"].values, by_names["msd"].values)
    assert by_names.attrs["n_blocks"] == 3 and by_names.attrs["r_max"] == 8.0
    with pytest.raises(InputError, match="unknown analysis option 'bloks'"):
        analyze(small, bloks=3)


def test_defaults_follow_a_small_box(small):
    half = float(small.attrs["box_length"]) / 2
    assert half < 40
    res = analyze(small, n_r=8, n_theta=12, n_xy=6, blocks=2)
    assert res.attrs["r_max"] == res.attrs["far_max"] == pytest.approx(half)
    assert "L/2" in res.attrs["box_defaults_note"]
    with pytest.raises(InputError, match="r_max"):  # given explicitly: used as given, so refused
        analyze(small, r_max=40.0)


def test_a_subset_of_particles_is_refused(small):
    with pytest.raises(InputError, match="all n = 300 particles"):
        small.isel(particle=slice(0, 100)).polyshear.analyze()
    with pytest.raises(InputError, match="all n = 300 particles"):
        small.isel(particle=slice(0, 100)).polyshear.d2min()


def test_submodules_after_import_polyshear():
    code = ("import polyshear; print(polyshear.simulate.run_simulation.__name__, polyshear.trajectory.open_trajectory"
            ".__name__, polyshear.analysis.analyze.__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["run_simulation", "open_trajectory", "analyze"]


def test_python_m_polyshear_beside_a_clone_named_polyshear(tmp_path):
    """An editable install, Python started in the folder that holds the clone ``polyshear/``
    (with its ``paper/`` folder): the namespace package it makes is set aside."""
    clone = tmp_path / "polyshear"
    (clone / "paper").mkdir(parents=True)
    (clone / "pyproject.toml").write_text("")
    root = Path(__file__).resolve().parent.parent
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run([sys.executable, str(Path(__file__).parent / "editable_boot.py"), str(root), "paper",
                          "--version"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == f"polyshear {__version__}"
    assert f"ignoring the folder {clone}" in run.stderr
