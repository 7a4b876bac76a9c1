"""A paper run on an HPC batch system: a dask-jobqueue cluster (``--cluster KIND``).

``python -m polyshear.paper --cluster slurm --jobs 8 --cluster-option account=ABC`` submits
``--jobs`` batch jobs, each one dask worker (one process, one thread: every step is
single-threaded), and runs the paper's steps on them as on any dask cluster. The workers
must see the ``--out`` folder (a shared file system); a job that ends (walltime,
pre-emption) loses at most the step it was running, which another worker resumes from
its checkpoint (``docs/paper.md``, "On an HPC batch system").

dask-jobqueue is optional (``pip install 'polyshear[cluster]'``) and imported only here.
``KIND`` ``local`` is dask-jobqueue's own test cluster: the same job machinery, jobs started
as local processes — for trying a recipe on a laptop, and for the tests.
"""

from __future__ import annotations

import contextlib
import logging
import re
import signal
import threading

from polyshear.errors import InputError

KINDS = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster", "lsf": "LSFCluster",
         "htcondor": "HTCondorCluster", "oar": "OARCluster", "moab": "MoabCluster", "local": "LocalCluster"}
# one single-threaded worker per job (every step is single-threaded); override any with --cluster-option
DEFAULTS = {"cores": 1, "processes": 1, "memory": "4GiB", "walltime": "02:00:00"}
_LISTS = ("job_extra_directives", "job_script_prologue", "worker_extra_args", "job_directives_skip")


def parse_options(items) -> dict:
    """``KEY=VALUE`` strings → keyword arguments of the dask-jobqueue cluster (see `DEFAULTS`).

    Whole numbers become ints; the list-valued keys (`_LISTS`) collect one item per use,
    e.g. ``--cluster-option job_extra_directives=--gres=none``.
    """
    options = dict(DEFAULTS)
    for item in items or ():
        key, sep, value = str(item).partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key.isidentifier():
            raise InputError(f"--cluster-option {item!r}: expected KEY=VALUE (for example memory=8GiB)")
        if key in _LISTS:
            options.setdefault(key, []).append(value)
        else:
            options[key] = int(value) if value.strip().lstrip("-").isdigit() else value
    for key in ("cores", "processes"):
        if not isinstance(options[key], int) or options[key] < 1:
            raise InputError(f"--cluster-option {key} must be a whole number >= 1 (got {options[key]!r})")
    return options


def cluster_class(kind: str):
    """The dask-jobqueue cluster class of ``kind`` (one of `KINDS`)."""
    if kind not in KINDS:
        raise InputError(f"--cluster {kind!r}: choose one of {', '.join(KINDS)}")
    # importing dask_jobqueue (its runner module) sets SIGINT to sys.exit(): a Ctrl-C would
    # then end the command with status 0 and no message; the handler is put back
    main = threading.current_thread() is threading.main_thread()
    handler = signal.getsignal(signal.SIGINT) if main else None
    try:
        if kind == "local":
            from dask_jobqueue.local import LocalCluster as cls
        else:
            import dask_jobqueue

            cls = getattr(dask_jobqueue, KINDS[kind])
    except ImportError:
        raise InputError("--cluster needs dask-jobqueue: pip install 'polyshear[cluster]'") from None
    finally:
        if handler is not None:  # None off the main thread, where signals cannot be set
            signal.signal(signal.SIGINT, handler)
    return cls


@contextlib.contextmanager
def open_client(kind: str, jobs: int, options: dict | None = None):
    """A `distributed.Client` on a dask-jobqueue cluster of ``jobs`` batch jobs.

    The jobs are submitted at once; steps wait in the scheduler until workers join, so a
    long queue only delays the run. An option the batch system's cluster class does not
    take is a one-line `InputError`.
    """
    from distributed import Client

    if isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1:
        raise InputError(f"--jobs must be a whole number >= 1 (got {jobs!r})")
    cluster = make_cluster(kind, options)
    with cluster, Client(cluster) as client:
        cluster.scale(jobs=int(jobs))
        yield client


def make_cluster(kind: str, options: dict | None = None):
    """The dask-jobqueue cluster of ``kind`` with ``options`` (no job submitted yet); an
    option its class does not take is a one-line `InputError`."""
    cls = cluster_class(kind)
    options = dict(DEFAULTS) if options is None else dict(options)
    try:
        return cls(silence_logs=logging.ERROR, scheduler_options={"dashboard_address": ":0"}, **options)
    except (TypeError, ValueError) as exc:
        raise InputError(f"--cluster {kind}: {_reason(exc)}") from None


def _reason(exc: Exception) -> str:
    """One short line for a cluster class's refusal (its own text names every argument it got)."""
    found = re.search(r"unexpected keyword argument '(\w+)'", str(exc))
    if found:
        return f"the batch system's cluster takes no option {found.group(1)!r} (--cluster-option)"
    return " ".join(str(exc).split())[:160]


def job_script(kind: str, options: dict | None = None) -> str:
    """The batch script one job would be submitted with (``--cluster ... --list`` prints it)."""
    with make_cluster(kind, options) as cluster:
        return cluster.job_script()


__all__ = ["DEFAULTS", "KINDS", "cluster_class", "job_script", "make_cluster", "open_client", "parse_options"]
