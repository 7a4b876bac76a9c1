"""``python -m polyshear.paper --cluster KIND``: a run on dask-jobqueue batch jobs (here
dask-jobqueue's ``local`` kind, the same job machinery with local processes) gives the
same numbers.json as a run without a cluster; bad cluster input is one line, exit 2."""

import subprocess
import sys

import pytest

from polyshear.errors import InputError
from polyshear.paper import catalog, jobqueue, make, presets
from polyshear.paper.paths import Layout

pytest.importorskip("dask_jobqueue")

TINY = ["n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2", "field_extent=5",
        "size_bins=6", "n_blocks=4", "dissipation=mean-field"]


def paper(*args):
    return subprocess.run([sys.executable, "-m", "polyshear.paper", *args], check=False, capture_output=True,
                          text=True, timeout=300)


def test_parse_options_defaults_lists_and_numbers():
    o = jobqueue.parse_options(["memory=8GiB", "cores=2", "job_extra_directives=--gres=none",
                                "job-extra-directives=--exclusive"])
    assert o["memory"] == "8GiB" and o["cores"] == 2 and o["processes"] == 1
    assert o["job_extra_directives"] == ["--gres=none", "--exclusive"]
    assert jobqueue.parse_options([]) == jobqueue.DEFAULTS


@pytest.mark.parametrize("item", ["memory", "=3", "cores=0", "processes=two"])
def test_parse_options_refuses(item):
    with pytest.raises(InputError):
        jobqueue.parse_options([item])


def test_job_script_of_a_batch_system_without_it_installed():
    script = jobqueue.job_script("slurm", jobqueue.parse_options(["account=abc", "walltime=04:00:00"]))
    assert "#SBATCH -A abc" in script and "#SBATCH -t 04:00:00" in script and "--nthreads 1" in script


@pytest.mark.parametrize("args, text", [
    (["--cluster", "slurm", "--cluster-option", "bogus=1"], "takes no option 'bogus'"),
    (["--cluster", "nope"], "choose one of"),
    (["--cluster", "local", "--scheduler", "tcp://127.0.0.1:1"], "exclude each other"),
    (["--cluster", "local", "--jobs", "0"], "--jobs must be"),
])
def test_bad_cluster_input_is_one_line_exit_2(tmp_path, args, text):
    r = paper("--figure", "numbers", "--out", str(tmp_path / "out"), *[a for t in TINY for a in ("--set", t)], *args)
    assert r.returncode == 2, r.stderr
    assert text in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out" / "numbers.json").exists()


def test_the_cluster_class_leaves_ctrl_c_alone():
    """dask_jobqueue's import sets SIGINT to sys.exit() (status 0, no message); ours puts it back."""
    code = ("import signal; from polyshear.paper import jobqueue; before = signal.getsignal(signal.SIGINT); "
            "jobqueue.cluster_class('slurm'); jobqueue.cluster_class('local'); "
            "print(signal.getsignal(signal.SIGINT) is before is signal.default_int_handler)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True", out.stderr


def test_missing_dask_jobqueue_is_named(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask_jobqueue", None)
    with pytest.raises(InputError, match=r"polyshear\[cluster\]"):
        jobqueue.cluster_class("slurm")


@pytest.mark.slow
def test_run_on_jobqueue_jobs_matches_an_inline_run(tmp_path):
    settings = presets.resolve("quick", TINY)
    chosen = catalog.select(["numbers"])
    calm = Layout(tmp_path / "calm")
    make.make(settings, chosen, calm, progress=False)
    r = paper("--figure", "numbers", "--out", str(tmp_path / "jobs"), "--cluster", "local", "--jobs", "2",
              "--no-progress", *[a for t in TINY for a in ("--set", t)])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "jobs" / "numbers.json").read_bytes() == calm.numbers_json.read_bytes()
