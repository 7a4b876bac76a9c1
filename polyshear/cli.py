"""``python -m polyshear {simulate,analyze}``: one parser, one place that turns bad input
into a one-line message and exit status 2.

Each subcommand lives with the code it drives and registers itself through
``add_arguments(parser)`` and ``run(args)`` (a module-level pair).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from polyshear.errors import InputError

SUBCOMMANDS = {
    "simulate": ("polyshear.simulate", "run one sheared simulation and write a NetCDF trajectory"),
    "analyze": ("polyshear.analysis.cli", "every analysis of one trajectory, written as one NetCDF Dataset"),
    "export": ("polyshear.export.cli", "a trajectory as GSD (HOOMD, freud, OVITO) or AMBER NetCDF (MDAnalysis)"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse already exits 2; keep it to one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m polyshear", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            importlib.import_module(module).add_arguments(p)
        except ModuleNotFoundError as exc:  # a subcommand not written yet must not break the others
            if exc.name != module:
                raise
            p.set_defaults(_module=None)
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
            print(f"python -m polyshear {args.command}: error: not available in this version", file=sys.stderr)
            return 2
        module = importlib.import_module(args._module)
    except KeyboardInterrupt:
        return interrupted("python -m polyshear")
    return run_guarded(module.run, args, f"python -m polyshear {args.command}")


def interrupted(prog: str) -> int:
    print(f"{prog}: interrupted", file=sys.stderr)
    return 130
