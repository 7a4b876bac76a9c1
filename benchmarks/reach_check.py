"""Pairs the flow-field binning finds against an all-pairs minimum-image count, for reaches up to L/2.

    python benchmarks/reach_check.py [--tree DIR]
    python benchmarks/reach_check.py --analyze RUN.nc --tree OLD_DIR

``--tree`` imports polyshear from another source tree (``git archive REV | tar -x -C DIR``),
to show what an earlier kernel missed. One random frame per box (N disks uniform in the box
of the spec's L at φ = 0.93, α = 10; Lees–Edwards offset 0.37 L; every disk a reference),
the default polar grid at the given r_max. Prints a Markdown table: pairs the kernel counted,
pairs within r_max by brute force, the fraction missed, and the fraction missed in the
outermost radial bin.

``--analyze RUN.nc`` instead runs ``python -m polyshear analyze`` with its defaults on the
trajectory twice, with polyshear from ``--tree`` and from this tree, and prints how far the
outputs moved against the statistical errors of the run.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def compare_analyze(run: Path, old: Path) -> None:
    """``--analyze``: the outputs of `analyze` with the old tree's polyshear and this one's."""
    import numpy as np
    import xarray as xr

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, tree in (("old", old), ("new", HERE)):
            env = dict(os.environ, PYTHONPATH=str(tree.resolve()))  # and cwd tmp: -m puts the cwd first
            path = Path(tmp) / f"{name}.nc"
            subprocess.run([sys.executable, "-m", "polyshear", "analyze", str(run), "--out", str(path), "--workers", "1",
                            "--no-progress"], check=True, env=env, cwd=tmp)
            out[name] = xr.load_dataset(path)
    a, b = out["old"], out["new"]
    print(f"`analyze` of {run.name} ({int(a.block_windows.sum())} windows), old tree {old} against this tree\n")
    print("| output | largest change | largest change / its error | rms change / error |")
    print("|---|---|---|---|")
    for key in ("a2_far", "size_a2", "msd", "d2min", "rstar", "beta"):
        change = np.abs(b[key].values - a[key].values)
        ratio = change / a[key + "_error"].values
        print(f"| {key} | {np.nanmax(change):.3g} | {np.nanmax(ratio):.3g} | {np.sqrt(np.nanmean(ratio ** 2)):.3g} |")
    c0, c1 = a["radial_flow_count"].values, b["radial_flow_count"].values
    print(f"\npairs in the named references' polar fields: {1 - c0.sum() / c1.sum():.2%} missing in the old tree's "
          f"(outermost radial bin: {1 - c0[:, -1].sum() / c1[:, -1].sum():.1%}); R* {float(a.rstar):.3f} ± "
          f"{float(a.rstar_error):.3f} -> {float(b.rstar):.3f} ± {float(b.rstar_error):.3f}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tree", type=Path, help="source tree to import polyshear from")
    p.add_argument("--analyze", type=Path, help="a trajectory: compare analyze's outputs, --tree against this tree")
    args = p.parse_args()
    if args.analyze:
        if not args.tree:
            raise SystemExit("--analyze needs --tree (the earlier source tree)")
        return compare_analyze(args.analyze, args.tree)
    if args.tree:
        sys.path.insert(0, str(args.tree.resolve()))
    import numpy as np

    import polyshear
    from polyshear import sizes
    from polyshear.analysis import fields
    from polyshear.box import minimum_image_array

    def side(n):
        return math.sqrt(n * math.pi * sizes.moments("exponential", 10.0)["mean_r2"] / 0.93)

    boxes = [(1000, None), (450, None), (450, 20.0), (800, 20.0), (1700, 40.0), (2500, 40.0)]
    print(f"polyshear from {Path(polyshear.__file__).parent}\n")
    print("| N | L | r_max | pairs counted | pairs by brute force | missed | missed in the outermost r bin |")
    print("|---|---|---|---|---|---|---|")
    for n, r_max in boxes:
        L = side(n)
        r_max = L / 2 if r_max is None else r_max
        rng = np.random.default_rng(n)
        pos = rng.random((n, 2)) * L
        disp = rng.normal(size=(n, 2))
        shift = 0.37 * L
        grid = fields.FieldGrid(r_max=r_max)
        everyone = fields.reference_classes(np.ones(n), [(0.0, 2.0)])
        counted = fields.bin_pairs(pos, disp, L, [shift], everyone, grid)["polar"][..., 0].sum(axis=(0, 2))
        brute = np.zeros(grid.n_r)
        for i in range(n):
            d = minimum_image_array(pos - pos[i], L, shift)
            r = np.hypot(d[:, 0], d[:, 1])
            r = r[(r > 0) & (r < r_max)]
            brute += np.bincount(np.minimum((r / r_max * grid.n_r).astype(int), grid.n_r - 1), minlength=grid.n_r)
        print(f"| {n} | {L:.1f} | {r_max:.2f}{' (L/2)' if r_max == L / 2 else ''} | {counted.sum():.0f} | "
              f"{brute.sum():.0f} | {1 - counted.sum() / brute.sum():.2%} | {1 - counted[-1] / brute[-1]:.1%} |")


if __name__ == "__main__":
    main()
