"""What the preset's two kinds of large step cost each other on two cores: ``accumulate``
and ``simulate``, each alone and beside the other (or beside a copy of itself).

The preset runs two one-thread workers, so an ``accumulate`` usually runs beside a
simulation. Each job here is a fresh process (as a worker's task is on its own core):

- accumulate: `polyshear.analysis.accumulate` (one thread) over the first windows of a
  contact trajectory at the paper's settings (α = 10, N = 2500, dt 0.4);
- simulate: `polyshear.simulate.run_simulation` of the same system to a short strain.

Per round (the conditions in a rotating order) every job runs alone and beside each job,
the timed parts started together after each process's warm-up; printed: the medians over
rounds of each job's wall and CPU seconds and of its per-round ratio to running alone.

    python benchmarks/pairing.py [--rounds 5] [--windows 200] [--strain 0.7] [--trajectory PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from host import cpu_name  # noqa: E402

SYSTEM = dict(n=2500, alpha=10.0, dissipation="contact", dt=0.4)
WARM_UP = 12.0  # seconds from the jobs' launch to their common start: imports, cached kernels, a first call


def wait_until(at: float) -> None:
    """Start the timed part of every job of a condition together, after their warm-ups."""
    if time.time() > at:
        print("warning: a warm-up outlasted the common start", file=sys.stderr)
    time.sleep(max(0.0, at - time.time()))


def job_accumulate(trajectory: str, windows: int, at: float) -> None:
    from polyshear.analysis import accumulate
    from polyshear.analysis.pipeline import AnalysisOptions
    from polyshear.trajectory import open_trajectory

    with open_trajectory(trajectory) as ds:
        part = ds.isel(frame=slice(0, windows + 1))
        accumulate(part.isel(frame=slice(0, 3)), AnalysisOptions(n_blocks=2), num_workers=1)  # compile / load
        wait_until(at)
        wall, cpu = time.perf_counter(), time.process_time()
        accumulate(part, AnalysisOptions(), num_workers=1)
        print(json.dumps(dict(wall=time.perf_counter() - wall, cpu=time.process_time() - cpu)))


def job_simulate(strain: float, at: float) -> None:
    from polyshear.simulate import run_simulation
    from polyshear.spec import SimulationSpec

    spec = SimulationSpec(**SYSTEM, strain=strain, transient=0.0, seed=0)
    with tempfile.TemporaryDirectory(prefix="pairing.") as tmp:
        run_simulation(spec.replace(strain=0.02), Path(tmp, "warm.nc"), progress=False)  # compile / load
        wait_until(at)
        wall, cpu = time.perf_counter(), time.process_time()
        run_simulation(spec, Path(tmp, "run.nc"), progress=False)
        print(json.dumps(dict(wall=time.perf_counter() - wall, cpu=time.process_time() - cpu)))


def start(job: str, args, at: float) -> subprocess.Popen:
    extra = ([args.trajectory, str(args.windows)] if job == "accumulate" else [str(args.strain)]) + [str(at)]
    return subprocess.Popen([sys.executable, __file__, "--job", job, *extra], stdout=subprocess.PIPE, text=True,
                            cwd=tempfile.gettempdir())


def run_together(jobs: list[str], args) -> list[dict]:
    """Start the jobs at once; each one's own timing of its timed part (after its warm-up)."""
    at = time.time() + WARM_UP
    procs = [start(job, args, at) for job in jobs]
    out = [p.communicate()[0] for p in procs]
    if any(p.returncode for p in procs):
        raise SystemExit(f"a job failed: {jobs}")
    return [json.loads(o.strip().splitlines()[-1]) for o in out]


def make_trajectory(path: Path, windows: int) -> None:
    from polyshear.simulate import run_simulation
    from polyshear.spec import SimulationSpec

    spec = SimulationSpec(**SYSTEM, seed=1)
    spec = spec.replace(strain=spec.transient + (windows + 1) * spec.record_every)
    print(f"(simulating {spec.n_frames} frames for the accumulate job into {path})", flush=True)
    run_simulation(spec, path, progress=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--windows", type=int, default=200, help="windows of the accumulate job")
    parser.add_argument("--strain", type=float, default=0.7, help="strain of the simulate job")
    parser.add_argument("--trajectory", default=None, help="a contact trajectory with at least --windows windows")
    parser.add_argument("--job", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.job:
        kind, *rest = args.job
        if kind == "accumulate":
            job_accumulate(rest[0], int(rest[1]), float(rest[2]))
        else:
            job_simulate(float(rest[0]), float(rest[1]))
        return
    tmp = tempfile.TemporaryDirectory(prefix="pairing.")
    if args.trajectory is None:
        args.trajectory = str(Path(tmp.name, "traj.nc"))
        make_trajectory(Path(args.trajectory), args.windows)
    conditions = [("accumulate",), ("simulate",), ("accumulate", "simulate"), ("accumulate", "accumulate"),
                  ("simulate", "simulate")]
    times = {c: [] for c in conditions}
    for k in range(args.rounds):
        for c in conditions[k % len(conditions):] + conditions[:k % len(conditions)]:
            times[c].append(run_together(list(c), args))
        print(f"(round {k + 1} of {args.rounds} done)", flush=True)
    alone = {job: [r[0] for r in times[(job,)]] for job in ("accumulate", "simulate")}
    print(f"\npairing.py, {time.strftime('%Y-%m-%d %H:%M')} UTC, {os.cpu_count()} cores of {cpu_name()}; "
          f"load average {os.getloadavg()[0]:.1f}; accumulate: {args.windows} windows, one thread; simulate: "
          f"contact, strain {args.strain}; alpha = 10, N = 2500, dt 0.4; medians of {args.rounds} rounds\n")
    print(f"{'job':>11} {'beside':>11} {'wall s':>8} {'CPU s':>8} {'wall / alone':>13} {'range':>12} {'CPU / alone':>12}")
    for job in ("accumulate", "simulate"):
        for c in conditions:
            if job not in c:
                continue
            beside = "nothing" if len(c) == 1 else c[1] if c[0] == job else c[0]
            mine = [r[c.index(job)] for r in times[c]]
            wall = [m["wall"] / a["wall"] for m, a in zip(mine, alone[job])]
            cpu = [m["cpu"] / a["cpu"] for m, a in zip(mine, alone[job])]
            print(f"{job:>11} {beside:>11} {statistics.median(m['wall'] for m in mine):>8.2f}"
                  f" {statistics.median(m['cpu'] for m in mine):>8.2f} {statistics.median(wall):>13.3f}"
                  f" {min(wall):>5.2f}-{max(wall):<6.2f} {statistics.median(cpu):>12.3f}")


if __name__ == "__main__":
    main()
