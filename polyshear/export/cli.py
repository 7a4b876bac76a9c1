"""``python -m polyshear export TRAJ.nc --format gsd|amber --out FILE``: a trajectory for other tools.

Bad input (an unknown format, a missing or invalid trajectory, an existing ``--out``
without ``--overwrite``, a missing optional package) is one line on stderr and exit
status 2, with nothing written.
"""

from __future__ import annotations

import argparse
import sys
import time

from polyshear.export import FORMATS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("trajectory", help="trajectory NetCDF file (data_schema/trajectory.json)")
    p.add_argument("--format", required=True, choices=FORMATS,
                   help="gsd: HOOMD-blue GSD (freud, OVITO); amber: AMBER NetCDF (MDAnalysis, cpptraj, OVITO)")
    p.add_argument("--out", required=True, help="file to write")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    p.add_argument("--unwrapped", action="store_true",
                   help="amber only: continuous positions instead of positions wrapped into the sheared cell")


def run(args: argparse.Namespace) -> int:
    from polyshear.export import export_file

    t0 = time.perf_counter()
    out = export_file(args.trajectory, args.format, args.out, overwrite=args.overwrite, unwrapped=args.unwrapped)
    print(f"wrote {out} ({args.format}, {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0
