"""``python -m polyshear.paper``: regenerate every figure and quoted number of the paper.

    python -m polyshear.paper [--preset quick|paper|ensemble] [--figure NAME ...] [--out DIR]
                              [--set KEY=VALUE ...] [--scheduler ADDRESS | --cluster KIND --jobs N] [--list]
    polyshear paper ...       (the same, as a subcommand of the polyshear command)

Simulations and analyses run on a dask.distributed cluster (``--scheduler ADDRESS``), on
batch jobs of an HPC system (``--cluster slurm --jobs N``, `polyshear.paper.jobqueue`) or
on a local one (2 worker processes, 1 thread each); every step is cached under
``<out>/cache`` by its parameters, so a second run recomputes nothing. Bad input (an
unknown figure, preset or key, a bad value, an unwritable folder) is one line on stderr,
exit status 2, and nothing written.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from polyshear import interrupts
from polyshear.cli import add_common, run_guarded
from polyshear.errors import InputError

PROG = "python -m polyshear.paper"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description=__doc__.splitlines()[0].strip("` :"))
    add_arguments(p)
    add_common(p)  # --version, --quiet as an alias of --no-progress
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``python -m polyshear.paper`` (and of ``polyshear paper``)."""
    p.add_argument("--preset", default="quick", help="quick (default, minutes), paper (the paper's parameters) or ensemble (paper runs as seed ensembles)")
    p.add_argument("--figure", nargs="+", metavar="NAME", help="only these figures/tables (see --list)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default paper/out)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one preset parameter (repeatable; see --list for the keys)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="address of a running dask scheduler")
    p.add_argument("--cluster", default=None, metavar="KIND",
                   help="run on an HPC batch system through dask-jobqueue: slurm, pbs, sge, lsf, htcondor, oar, moab "
                        "(local: the same machinery with local processes); needs polyshear[cluster]")
    p.add_argument("--jobs", type=int, default=2, help="batch jobs (one single-threaded worker each) for --cluster "
                                                       "(default 2)")
    p.add_argument("--cluster-option", dest="cluster_options", action="append", default=[], metavar="KEY=VALUE",
                   help="a dask-jobqueue cluster argument for --cluster, e.g. memory=8GiB, walltime=04:00:00, "
                        "account=NAME, queue=NAME (repeatable)")
    p.add_argument("--list", action="store_true", help="print figures, their requirements and the settings, then exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_folder(out: Path) -> Path:
    """Refuse an ``out`` that cannot become a writable folder, without creating anything."""
    out = out.expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    existing = out
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"--out {out} is not writable ({existing} is a file)")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"--out {out} is not writable")
    return out


def writable_folder(out: Path) -> Path:
    """Create ``out`` if needed and check that files can be written in it."""
    out = check_folder(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise InputError(f"--out {out} is not writable ({exc.strerror})") from None
    return out


def run(args) -> int:
    from polyshear.paper import (
        catalog,
        jobqueue,
        make,
        paths,
        presets,
        scheduler,
        steps,
    )

    settings = presets.resolve(args.preset, args.overrides)
    selected = catalog.select(args.figure)
    plans = make.plan(selected, settings)  # builds and validates every step before anything runs
    if args.scheduler and args.cluster:
        raise InputError("--scheduler and --cluster exclude each other: give one")
    cluster_options = jobqueue.parse_options(args.cluster_options) if args.cluster else None
    if args.list:
        print(steps.describe(selected, plans, settings))
        if args.cluster:
            print(f"\none batch job of --cluster {args.cluster} (x {args.jobs}):\n"
                  + jobqueue.job_script(args.cluster, cluster_options))
        return 0
    out = check_folder(args.out or paths.default_out())
    opened = jobqueue.open_client(args.cluster, args.jobs, cluster_options) if args.cluster else \
        scheduler.open_client(args.scheduler)
    with opened as client:
        layout = paths.Layout(writable_folder(out))
        summary = make.make(settings, selected, layout, client=client, progress=not args.no_progress)
    r = summary.report
    print(f"{PROG}: preset {settings.preset}: {len(r.computed)} step(s) computed, {len(r.hits)} from cache, "
          f"{len(summary.outputs)} file(s) written to {layout.out} in {summary.seconds:.1f} s")
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return run_guarded(run, args, PROG)


if __name__ == "__main__":
    status = main()
    interrupts.ignored_from_now()  # the work is done: no death by SIGINT during the interpreter's teardown
    sys.exit(status)
