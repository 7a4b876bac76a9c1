"""The whole ``python -m polyshear.paper --preset NAME`` from an empty ``--out``: this tree
against an older one, alternating, wall time and the steps' own seconds per kind.

Each round runs the command once per tree, in a fresh process, from an empty folder (two
local workers, the command's defaults), the order alternating between rounds. The older
tree is a checkout put first on ``PYTHONPATH`` (``git archive REV | tar -x -C DIR``); a
first unrecorded run per tree compiles its kernels into that tree's Numba cache. Printed:
per round and tree the command's wall time and exit status, and per tree the median wall
time and the medians of the steps' recorded seconds summed per kind (their
``.record.json``), so a change in one kind of step shows beside the whole. Each run is
followed by the same command on the same folder, every step a cache hit: its wall time is
reading the cached results and drawing every figure and table.

    python benchmarks/preset_ab.py --baseline /tmp/old [--preset quick] [--rounds 2] [--no-warm-up]
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_preset(tree: Path | None, preset: str) -> tuple[float, int, dict, float]:
    """(wall seconds, exit status, seconds summed per step kind) of one run from an empty --out,
    and the wall seconds of the same command run again there (all cached)."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    with tempfile.TemporaryDirectory(prefix="preset_ab.") as out:
        command = [sys.executable, "-m", "polyshear.paper", "--preset", preset, "--out", out]
        start = time.perf_counter()
        done = subprocess.run(command, env=env, cwd=tempfile.gettempdir(), capture_output=True, text=True)
        wall = time.perf_counter() - start
        start = time.perf_counter()
        again = subprocess.run(command, env=env, cwd=tempfile.gettempdir(), capture_output=True, text=True)
        redraw = time.perf_counter() - start
        kinds = collections.Counter()
        for record in Path(out, "cache").glob("*/*.record.json"):
            rec = json.loads(record.read_text())
            kinds[rec["kind"]] += rec["wall_seconds"]
        for run in (done, again):
            if run.returncode:
                print(run.stderr[-2000:], file=sys.stderr)
    return wall, done.returncode or again.returncode, dict(kinds), redraw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="a checkout of the older revision")
    parser.add_argument("--preset", default="quick")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--no-warm-up", action="store_true", help="skip the unrecorded first run per tree")
    args = parser.parse_args()
    trees = {"old": args.baseline.resolve(), "new": None}
    if not args.no_warm_up:
        for name, tree in trees.items():
            wall, rc, _, _ = run_preset(tree, args.preset)
            print(f"warm-up {name}: {wall:.1f} s, exit {rc}", flush=True)
    walls = {name: [] for name in trees}
    redraws = {name: [] for name in trees}
    kinds = {name: collections.defaultdict(list) for name in trees}
    for k in range(args.rounds):
        for name in (list(trees) if k % 2 == 0 else reversed(list(trees))):
            wall, rc, per_kind, redraw = run_preset(trees[name], args.preset)
            print(f"round {k + 1} {name}: {wall:.1f} s, again {redraw:.1f} s, exit {rc}", flush=True)
            if rc:
                raise SystemExit(f"the {name} tree's run failed (exit {rc})")
            walls[name].append(wall)
            redraws[name].append(redraw)
            for kind, seconds in per_kind.items():
                kinds[name][kind].append(seconds)
    print(f"\n--preset {args.preset} from an empty --out, {args.rounds} rounds, medians (old: {args.baseline})\n")
    names = sorted(set(kinds["old"]) | set(kinds["new"]), key=lambda kind: -statistics.median(kinds["old"][kind] or [0]))
    print("| | old s | new s | old / new |")
    print("|---|---|---|---|")
    old, new = statistics.median(walls["old"]), statistics.median(walls["new"])
    print(f"| whole command, wall | {old:.1f} | {new:.1f} | {old / new:.3f} |")
    old_again, new_again = statistics.median(redraws["old"]), statistics.median(redraws["new"])
    print(f"| the same command again, all cached, wall | {old_again:.1f} | {new_again:.1f} | "
          f"{old_again / new_again:.3f} |")
    for kind in names:
        a, b = statistics.median(kinds["old"][kind] or [0]), statistics.median(kinds["new"][kind] or [0])
        print(f"| {kind} (steps' seconds summed) | {a:.1f} | {b:.1f} | {a / b if b else float('nan'):.3f} |")


if __name__ == "__main__":
    main()
