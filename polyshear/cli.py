"""``polyshear {simulate,analyze,export,paper}`` (also ``python -m polyshear ...``): one parser,
one vocabulary, one place that turns bad input into a one-line message and exit status 2.

Each subcommand lives with the code it drives and registers itself through
``add_arguments(parser)`` and ``run(args)`` (a module-level pair). Every subcommand takes
``--version`` and ``--no-progress`` (``--quiet`` is a hidden alias), added here so that
the vocabulary cannot drift between commands.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from polyshear.errors import InputError
from polyshear.version import __version__

PROG = "polyshear"
DESCRIPTION = """\
polyshear simulates slowly sheared, dense 2D packings of polydisperse soft disks (the
Durian bubble model with Lees-Edwards boundaries, Numba) and measures how their nonaffine
motion depends on disk size (dask/xarray): <dr_NA^2>(R), flow fields around reference
disks, the cos 2theta amplitude A2 and its zero crossing R* (Jiang, Sussman & Weeks)."""
EPILOG = """\
examples:
  polyshear simulate --alpha 10 --n 2500 --strain 2 --out run.nc
  polyshear analyze run.nc --out results.nc
  polyshear export run.nc --format gsd --out run.gsd
  polyshear paper --preset quick

In Python: import polyshear; ds = polyshear.open_trajectory("run.nc"); res = ds.polyshear.analyze()
Lengths are in units of the mean radius <R>, time in tau = b<R>/k (data_schema/README.md)."""

SUBCOMMANDS = {
    "simulate": ("polyshear.simulate", "run one sheared simulation and write a NetCDF trajectory"),
    "analyze": ("polyshear.analysis.cli", "every analysis of one trajectory, written as one NetCDF Dataset"),
    "export": ("polyshear.export.cli", "a trajectory as GSD (HOOMD, freud, OVITO) or AMBER NetCDF (MDAnalysis)"),
    "paper": ("polyshear.paper.__main__", "regenerate every figure and quoted number of the paper"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse already exits 2; keep it to one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def add_common(parser: argparse.ArgumentParser) -> None:
    """``--version`` and the progress flag (``--no-progress``, hidden alias ``--quiet``)."""
    parser.add_argument("--version", action="version", version=f"polyshear {__version__}")
    options = parser._option_string_actions  # flags the subcommand already registered
    if "--no-progress" not in options:
        parser.add_argument("--no-progress", action="store_true", help="no progress bar or messages")
    if "--quiet" not in options:
        parser.add_argument("--quiet", dest="no_progress", action="store_true", help=argparse.SUPPRESS)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"polyshear {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND",
                                title="commands (polyshear COMMAND --help for each)")
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            importlib.import_module(module).add_arguments(p)
        except ModuleNotFoundError as exc:  # a subcommand not written yet must not break the others
            if exc.name != module:
                raise
            p.set_defaults(_module=None)
        add_common(p)
    return parser


def run_guarded(run, args, prog: str) -> int:
    """Call ``run(args)``; an `InputError` becomes one line on stderr and status 2."""
    try:
        return run(args) or 0
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted(prog)


def main(argv=None) -> int:
    try:
        parser = build_parser()  # imports every subcommand: seconds of start-up a Ctrl-C may interrupt
        args = parser.parse_args(argv)
        if args._module is None:
            print(f"{PROG} {args.command}: error: not available in this version", file=sys.stderr)
            return 2
        module = importlib.import_module(args._module)
    except KeyboardInterrupt:
        return interrupted(PROG)
    return run_guarded(module.run, args, f"{PROG} {args.command}")


def interrupted(prog: str) -> int:
    print(f"{prog}: interrupted", file=sys.stderr)
    return 130
