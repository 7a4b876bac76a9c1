"""What the ``simulate`` command costs beyond the integrator's steps, per step.

For each model, in a fresh process per round: a warm-up command (compiles or loads the
kernels, imports everything), then, in alternating order, the full command line
(``polyshear.cli.main(["simulate", ...])``: frames, energy/stress and energy-balance log,
commits with their checkpoints and fsyncs, the progress bar, the finished NetCDF file and
its rename) and the same schedule's steps alone (one ``Integrator.advance`` call from the
same packing), twice each, and a two-frame command (its fixed costs: parameters, output
checks, opening and closing files). The packing is built once per process and handed to
the command (it is deterministic and not a per-step cost). Per round the ratio command /
steps of the process's CPU time (and of wall time, which holds the fsyncs), and the
command's cost per step beyond its fixed costs against a step alone; the table gives
medians over the rounds.

With ``--baseline TREE`` (a checkout of an older revision, e.g. ``git archive REV | tar -x
-C /tmp/old_sim``) every round runs the same worker under both trees, alternating which
goes first, and the table adds the old / new ratio of the command's cost per step.

``--commits`` times instead the part of the command that writes: in a fresh process per
tree and round, the frames of a run from sample 0 committed to a `PartialRun` in groups of
``--group`` frames (group file, checkpoint, fsyncs, and the finished file written as they
arrive, as `run_simulation` does), CPU time per frame, beside one frame of mean-field steps
(``steps_per_frame`` steps, one `advance` call) timed in the same process, and the parts
of the commit (the zip members of `np.savez`, the stacking, the finished file's writer, the
fsyncs; CPU time inside each, by wrapping them for the round).

    python benchmarks/cli_overhead.py [--n 2500] [--strain 1.2] [--rounds 5]
        [--models mean-field mean-field-harmonic contact] [--baseline /tmp/old_sim]
    python benchmarks/cli_overhead.py --commits [--frames 400] [--group 50] [--baseline /tmp/old_sim]

``--loop`` splits the command's own wall time from its steps', inside one command (so a
change of the machine's speed between runs does not enter): in a fresh process per tree and
round, the command with every `Integrator.advance` call timed; the run loop's own time is
the wall time from the first call's start to the last call's end minus the calls' time
(building samples, commits or their hand-off, the progress bar), the tail the time from
the last call's end to the command's return (the last commit, closing and renaming the
file), and the main thread's CPU time outside the calls beside them.

    python benchmarks/cli_overhead.py --loop [--strain 1.2] [--rounds 5] [--baseline /tmp/old_sim]

``--calls`` times, in this process, what a run's one `advance` call per sample costs beyond
the steps: from a sheared state (mean-field, N = ``--n``), ``--samples`` calls of
``steps_per_frame`` steps with ``observe=True`` (a run's calls), the same calls without
observing, and one call of all the steps, interleaved round by round (CPU time, medians of
per-round ratios to the one call); then, in a fresh process per tree and round, the fixed
cost of an observing and of a plain call, 2 T(1 step) − T(2 steps) from pairs of calls back
to back, in steps of the same process.

    python benchmarks/cli_overhead.py --calls [--samples 40] [--rounds 15] [--pairs 900] [--baseline /tmp/old_sim]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
# name -> command-line flags (besides --n and --strain); the spec's defaults otherwise
MODELS = {
    "mean-field": ["--dissipation", "mean-field"],  # durian law, dt 0.4
    "mean-field-harmonic": ["--dissipation", "mean-field", "--contact-law", "harmonic", "--dt", "0.1"],
    "contact": ["--dissipation", "contact"],
}


def worker(model: str, n: int, strain: float, order: str) -> dict:
    """One round in this process: warm-up, then the command ("c"), the steps alone ("s") and
    the command of a two-frame run ("t", its fixed costs) in ``order``; times summed per kind."""
    from polyshear import cli, packing, simulate
    from polyshear.dynamics import Integrator, State

    argv = ["simulate", "--n", str(n), *MODELS[model]]
    args = cli.build_parser().parse_args(argv + ["--strain", str(strain)])
    spec = simulate.SimulationSpec(**{field: getattr(args, field) for _, field, _, _ in simulate._FLAGS})
    built = packing.jammed_packing(spec)
    packing.jammed_packing = lambda _spec: tuple(a.copy() if hasattr(a, "copy") else a for a in built)
    radii, positions, box_length = built
    steps = simulate.schedule(spec)[-1][0]
    tiny = spec.transient + spec.record_every
    out = {"steps": steps, "tiny_steps": simulate.schedule(spec.replace(strain=tiny))[-1][0]}
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR", "/tmp")) as folder, \
            open(os.devnull, "w") as null, contextlib.redirect_stderr(null):
        assert cli.main(argv + ["--strain", str(tiny), "--out", f"{folder}/warm.nc"]) == 0

        def command(total=strain):
            Path(folder, "run.nc").unlink(missing_ok=True)
            assert cli.main(argv + ["--strain", str(total), "--out", f"{folder}/run.nc"]) == 0

        def steps_only():
            Integrator(spec, radii, box_length).advance(State.at_rest(positions), steps)

        for what in order:
            run = {"c": command, "s": steps_only, "t": lambda: command(tiny)}[what]
            cpu, wall = time.process_time(), time.perf_counter()
            run()
            key = {"c": "command", "s": "steps", "t": "tiny"}[what]
            out[f"{key}_cpu"] = out.get(f"{key}_cpu", 0.0) + time.process_time() - cpu
            out[f"{key}_wall"] = out.get(f"{key}_wall", 0.0) + time.perf_counter() - wall
    out["repeats"] = order.count("c")
    return out


def loop_worker(model: str, n: int, strain: float) -> dict:
    """The command's own time inside its run loop and after it (``--loop``), one run after a warm-up."""
    from polyshear import cli, dynamics, partial

    argv = ["simulate", "--n", str(n), *MODELS[model]]
    inner, spent, calls, commits = dynamics.Integrator.advance, {}, [], []

    def timed(self, *a, **k):
        wall, cpu = time.perf_counter(), time.thread_time()
        if "first" not in spent:
            spent.update(first=wall, first_cpu=cpu)
        try:
            return inner(self, *a, **k)
        finally:
            spent["last"], spent["last_cpu"] = time.perf_counter(), time.thread_time()
            spent["calls"] += spent["last"] - wall
            spent["calls_cpu"] += spent["last_cpu"] - cpu
            spent["n"] += 1
            calls.append((wall, spent["last"], spent["last_cpu"] - cpu))

    writes = getattr(partial.PartialRun, "_commit_now", None)  # the background thread's commit (absent: old tree)

    def timed_write(self, *a, **k):
        start = time.perf_counter()
        try:
            return writes(self, *a, **k)
        finally:
            commits.append((start, time.perf_counter()))

    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR", "/tmp")) as folder, \
            open(os.devnull, "w") as null, contextlib.redirect_stderr(null):
        assert cli.main(argv + ["--strain", "0.21", "--out", f"{folder}/warm.nc"]) == 0
        dynamics.Integrator.advance = timed
        if writes is not None:
            partial.PartialRun._commit_now = timed_write
        spent.update(calls=0.0, calls_cpu=0.0, n=0)
        assert cli.main(argv + ["--strain", str(strain), "--out", f"{folder}/run.nc"]) == 0
        end = time.perf_counter()
    loop, loop_cpu = spent["last"] - spent["first"], spent["last_cpu"] - spent["first_cpu"]
    # a call's wall time beyond its thread's CPU time: waits (for the GIL, or for the machine)
    # the CPU time of a call that ran beside a background commit, against its neighbours' that did not
    beside = [any(a < e and b > s for s, e in commits) for a, b, _ in calls]
    slowdown = []
    for i, (_, _, cpu) in enumerate(calls[1:], 1):  # the first call builds the list
        alone = [c for j, (_, _, c) in enumerate(calls[max(1, i - 6):i + 7], max(1, i - 6)) if not beside[j]]
        if beside[i] and alone:
            slowdown.append(cpu / statistics.median(alone))
    return dict(calls=spent["calls"], own=loop - spent["calls"], tail=end - spent["last"], n_calls=spent["n"],
                own_cpu=loop_cpu - spent["calls_cpu"], waits=spent["calls"] - spent["calls_cpu"], slowdown=slowdown)


def loop(trees: dict, args) -> None:
    for model in args.models:
        runs = {name: [] for name in trees}
        for k in range(args.rounds):
            for name in (list(trees) if k % 2 == 0 else list(trees)[::-1]):
                runs[name].append(spawn(trees[name], f"loop:{model}", args.n, args.strain, ""))
            print(f"  {model} loop round {k + 1}/{args.rounds} done", file=sys.stderr, flush=True)
        print(f"\n{model}, N = {args.n}, strain {args.strain}: the command's own wall time beside its "
              f"`advance` calls, medians of {args.rounds} rounds (one process per tree and round)\n")
        print("| tree | calls | calls s | loop's own / calls | range of rounds | its main-thread CPU / calls | "
              "calls' wall beyond their CPU / calls | tail ms | a call beside a commit / its neighbours, CPU |"
              "\n|---|---|---|---|---|---|---|---|---|")
        for name, rows in runs.items():
            med = lambda f, rows=rows: statistics.median(f(r) for r in rows)  # noqa: E731
            own = [r["own"] / r["calls"] for r in rows]
            print(f"| {name} | {rows[0]['n_calls']} | {med(lambda r: r['calls']):.2f} | {statistics.median(own):.2%} | "
                  f"{min(own):.2%}-{max(own):.2%} | {med(lambda r: r['own_cpu'] / r['calls']):.2%} | "
                  f"{med(lambda r: r['waits'] / r['calls']):.2%} | "
                  f"{1e3 * med(lambda r: r['tail']):.0f} | {_beside(rows)} |")


def _beside(rows) -> str:
    ratios = [x for r in rows for x in r.get("slowdown", [])]
    if not ratios:
        return "no background commits"
    q1, _, q3 = statistics.quantiles(ratios, n=4)
    return f"{statistics.median(ratios):.3f} ({len(ratios)} calls, quartiles {q1:.3f}-{q3:.3f})"


def sheared_mean_field(n: int, warm_frames: int):
    """(spec, radii, box side, integrator, state): the mean-field N = ``n`` packing after
    ``warm_frames`` frames of steps (compilation, and past the start from rest)."""
    from polyshear import packing, simulate
    from polyshear.dynamics import Integrator, State

    spec = simulate.SimulationSpec(n=n, dissipation="mean-field")
    radii, positions, box_length = packing.jammed_packing(spec)
    integrator, state = Integrator(spec, radii, box_length), State.at_rest(positions)
    integrator.advance(state, warm_frames * spec.steps_per_frame)
    return spec, radii, box_length, integrator, state


def commit_worker(n: int, frames: int, group: int) -> dict:
    """CPU seconds per frame of committing ``frames`` frames in groups of ``group`` (writer
    live), and of one frame of mean-field steps."""
    import numpy as np

    from polyshear import trajectory
    from polyshear.partial import SCALAR_KEYS
    from polyshear.writer import POWER_KEYS

    spec, radii, box_length, integrator, state = sheared_mean_field(n, 1)
    cpu = time.process_time()
    integrator.advance(state, 4 * spec.steps_per_frame)
    frame_cpu = (time.process_time() - cpu) / 4
    parts = _wrap_parts()
    zero = {k: np.float64(0.0) for k in SCALAR_KEYS + POWER_KEYS if k != "step"}

    def frame(i):  # a frame's arrays, made as a run copies them from its state
        return state.positions + 1e-9 * i, state.images.copy()
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR", "/tmp")) as folder:
        run = trajectory.PartialRun(Path(folder) / "t.nc")
        run.lock()
        run.start(spec, radii, state.positions, box_length)  # the packing's record: only its size matters here
        run.discard_uncommitted(0)
        run.start_writer(spec, frames)
        cpu = time.process_time()
        for first in range(0, frames, group):
            batch = {i: dict(step=np.int64(i), **zero, **dict(zip(("position", "image"), frame(i))))
                     for i in range(first, min(frames, first + group))}
            run.commit(batch, dict(positions=state.positions, images=state.images,
                                   velocities=state.nonaffine_velocity, step=np.int64(first)))
        commit_cpu = (time.process_time() - cpu) / frames
        run.remove()
        # the same frames' bytes appended raw to one file in this process (fsync per group)
        cpu = time.process_time()
        with open(Path(folder) / "bare.bin", "wb") as f:
            for first in range(0, frames, group):
                for i in range(first, min(frames, first + group)):
                    f.writelines(array.data for array in frame(i))
                f.flush()
                os.fsync(f.fileno())
        bare_cpu = (time.process_time() - cpu) / frames
    return {"commit": commit_cpu, "frame": frame_cpu, "bare append of the same bytes": bare_cpu,
            **{k: v / frames for k, v in parts.items()}}


PARTS = {"np.savez (group files, checkpoints)": ("numpy", "savez"), "np.stack (a group's samples)": ("numpy", "stack"),
         "finished file (writer, NetCDF)": ("polyshear.partial", "PartialRun._feed"),
         "fsync": ("polyshear.atomic", "os.fsync")}


def _wrap_parts() -> dict:
    """Wrap the PARTS so that each adds its CPU time to the returned dict (this process only)."""
    import importlib

    spent = dict.fromkeys(PARTS, 0.0)
    for label, (module, name) in PARTS.items():
        owner = importlib.import_module(module)
        *path, attr = name.split(".")
        for step in path:
            owner = getattr(owner, step)
        inner = getattr(owner, attr)

        def timed(*a, _inner=inner, _label=label, **k):
            start = time.process_time()
            try:
                return _inner(*a, **k)
            finally:
                spent[_label] += time.process_time() - start
        setattr(owner, attr, timed)
    return spent


def calls(n: int, frames: int, rounds: int) -> None:
    from polyshear.dynamics import Integrator

    spec, radii, box_length, _, state = sheared_mean_field(n, 16)
    per = spec.steps_per_frame

    def run(kind):
        s, integ = state.copy(), Integrator(spec, radii, box_length)
        start = time.process_time()
        if kind == "one call":
            integ.advance(s, frames * per)
        else:
            for _ in range(frames):
                integ.advance(s, per, observe=kind == "a call per sample, observing")
        return time.process_time() - start

    kinds = ("one call", "a call per sample, observing", "a call per sample, not observing")
    times = {k: [] for k in kinds}
    for r in range(rounds):
        for kind in (kinds if r % 2 == 0 else kinds[::-1]):
            times[kind].append(run(kind))
    print(f"\nN = {n}, mean-field, {frames} samples of {per} steps from a sheared state; CPU time, {rounds} "
          "interleaved rounds\n")
    print("| calls | s (median) | / one call (median of rounds) | range |\n|---|---|---|---|")
    for kind in kinds:
        ratios = [t / o for t, o in zip(times[kind], times["one call"])]
        print(f"| {kind} | {statistics.median(times[kind]):.3f} | {statistics.median(ratios):.3f} | "
              f"{min(ratios):.3f}-{max(ratios):.3f} |")


def fixed_worker(n: int, pairs: int) -> dict:
    """The fixed cost of an observing and of a plain call, 2 T(1 step) − T(2 steps), from
    pairs of calls back to back (the machine's drift cancels), and a step (wall, medians)."""
    spec, radii, box_length, integ, state = sheared_mean_field(n, 16)
    out = {}
    for _ in range(3):  # interleaved blocks of both kinds
        for observe in (True, False):
            for _ in range(pairs // 3):
                one = time.perf_counter()
                integ.advance(state, 1, observe=observe)
                two = time.perf_counter()
                integ.advance(state, 2, observe=observe)
                out.setdefault(observe, []).append((two - one, time.perf_counter() - two))
    fixed = {k: statistics.median(2 * a - b for a, b in v) for k, v in out.items()}
    return dict(observing=fixed[True], plain=fixed[False], step=statistics.median(b - a for a, b in out[True]),
                steps_per_frame=spec.steps_per_frame)


def fixed_costs(trees: dict, args) -> None:
    runs = {name: [] for name in trees}
    for k in range(args.rounds):
        for name in (list(trees) if k % 2 == 0 else list(trees)[::-1]):
            runs[name].append(spawn(trees[name], "fixed", args.n, 0.0, "", ["--frames", str(args.pairs)]))
        print(f"  fixed-cost round {k + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    per = runs["new"][0]["steps_per_frame"]
    print(f"\nN = {args.n}, mean-field: a call's fixed cost, 2 T(1 step) − T(2 steps) over {args.pairs} pairs of "
          f"calls per kind, in steps of the same process; medians of {args.rounds} rounds (one process per tree "
          "and round)\n")
    print(f"| tree | observing call, steps | plain call, steps | a step µs | an observing call per {per} steps |"
          "\n|---|---|---|---|---|")
    for name, rows in runs.items():
        med = lambda f, rows=rows: statistics.median(f(r) for r in rows)  # noqa: E731
        print(f"| {name} | {med(lambda r: r['observing'] / r['step']):.2f} | {med(lambda r: r['plain'] / r['step']):.2f} | "
              f"{1e6 * med(lambda r: r['step']):.0f} | {med(lambda r: r['observing'] / r['step']) / per:.2%} |")


def spawn(tree: Path, model: str, n: int, strain: float, order: str, extra=()) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run([sys.executable, __file__, "--worker", model, "--n", str(n), "--strain", str(strain),
                           "--order", order, *extra], env=env, cwd=tree, capture_output=True, text=True, check=False)
    if proc.returncode:
        raise SystemExit(f"worker under {tree} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2500)
    parser.add_argument("--strain", type=float, default=1.2, help="total strain of each run (transient 0.2 included)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--models", nargs="+", default=["mean-field", "mean-field-harmonic"], choices=list(MODELS))
    parser.add_argument("--baseline", type=Path, help="a checkout of the revision to compare against")
    parser.add_argument("--commits", action="store_true", help="time the committing of frames instead")
    parser.add_argument("--loop", action="store_true", help="split the command's own time from its steps'")
    parser.add_argument("--calls", action="store_true", help="time a call per sample against one call, in-process")
    parser.add_argument("--samples", type=int, default=40, help="--calls: samples (calls) per round")
    parser.add_argument("--frames", type=int, default=400, help="--commits: frames per round")
    parser.add_argument("--pairs", type=int, default=900, help="--calls: pairs of calls per kind for the fixed cost")
    parser.add_argument("--group", type=int, default=50, help="--commits: frames per commit")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--order", default="cs", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker == "commits":
        print(json.dumps(commit_worker(args.n, args.frames, args.group)))
        return
    if args.worker == "fixed":
        print(json.dumps(fixed_worker(args.n, args.frames)))
        return
    if args.worker and args.worker.startswith("loop:"):
        print(json.dumps(loop_worker(args.worker.split(":", 1)[1], args.n, args.strain)))
        return
    if args.worker:
        print(json.dumps(worker(args.worker, args.n, args.strain, args.order)))
        return
    trees = {"new": HERE} | ({"old": args.baseline.resolve()} if args.baseline else {})
    if args.calls:
        calls(args.n, args.samples, args.rounds)
        fixed_costs(trees, args)
        return
    if args.commits:
        commits(trees, args)
        return
    if args.loop:
        loop(trees, args)
        return
    rows = []
    for model in args.models:
        results = {name: [] for name in trees}
        for k in range(args.rounds):
            names = list(trees) if k % 2 == 0 else list(trees)[::-1]
            for name in names:
                results[name].append(spawn(trees[name], model, args.n, args.strain,
                                           "cstsct" if k % 2 == 0 else "sctcts"))
            print(f"  {model} round {k + 1}/{args.rounds} done", file=sys.stderr, flush=True)
        for name, runs in results.items():
            per_step = lambda key: statistics.median(r[key] / r["repeats"] / r["steps"] * 1e6 for r in runs)  # noqa: E731
            ratio = lambda kind: statistics.median(r[f"command_{kind}"] / r[f"steps_{kind}"] for r in runs)  # noqa: E731
            # the command's cost per extra step beyond its fixed costs (the two-frame run), against a step alone
            marginal = [(r["command_cpu"] - r["tiny_cpu"]) / (r["steps"] - r["tiny_steps"])
                        / (r["steps_cpu"] / r["steps"]) for r in runs]
            row = dict(model=model, tree=name, steps=runs[0]["steps"], step_us=per_step("steps_cpu"),
                       command_us=per_step("command_cpu"), cpu=ratio("cpu"), wall=ratio("wall"),
                       spread=(min(r["command_cpu"] / r["steps_cpu"] for r in runs),
                               max(r["command_cpu"] / r["steps_cpu"] for r in runs)),
                       marginal=statistics.median(marginal),
                       fixed_ms=statistics.median(1e3 * (r["tiny_cpu"] / r["repeats"] - r["tiny_steps"] * r["steps_cpu"]
                                                        / r["repeats"] / r["steps"]) for r in runs))
            if name == "new" and "old" in results:
                row["old_over_new"] = statistics.median(o["command_cpu"] / o["steps_cpu"] / (r["command_cpu"] / r["steps_cpu"])
                                                        for o, r in zip(results["old"], runs))
            rows.append(row)
    print(f"\nN = {args.n}, strain {args.strain} (transient 0.2), {args.rounds} rounds, medians of per-round ratios "
          "(CPU time of the process; wall time holds the fsyncs)\n")
    print("| model | tree | steps | steps alone (µs/step) | command (µs/step) | command / steps, CPU | "
          "range of rounds | command / steps, wall | per extra step / step alone | fixed cost (ms) |"
          + (" old / new, command ÷ steps |" if args.baseline else ""))
    print("|---|---|---|---|---|---|---|---|---|---|" + ("---|" if args.baseline else ""))
    for r in rows:
        extra = f" {r['old_over_new']:.3f} |" if "old_over_new" in r else (" |" if args.baseline else "")
        print(f"| {r['model']} | {r['tree']} | {r['steps']} | {r['step_us']:.1f} | {r['command_us']:.1f} | "
              f"{r['cpu']:.3f} | {r['spread'][0]:.3f}-{r['spread'][1]:.3f} | {r['wall']:.3f} | {r['marginal']:.3f} | "
              f"{r['fixed_ms']:.0f} |{extra}")


def commits(trees: dict, args) -> None:
    runs = {name: [] for name in trees}
    for k in range(args.rounds):
        for name in (list(trees) if k % 2 == 0 else list(trees)[::-1]):
            runs[name].append(spawn(trees[name], "commits", args.n, 0.0, "", ["--frames", str(args.frames),
                                                                                "--group", str(args.group)]))
        print(f"  commits round {k + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    print(f"\nN = {args.n}, {args.frames} frames committed in groups of {args.group} with the finished file "
          f"written as they arrive; CPU time, medians of {args.rounds} rounds (one process per tree and round)\n")
    print("| tree | commit + write, ms per frame | one frame of mean-field steps, ms | commit / frame of steps |"
          + (" old / new, commit per frame (median of rounds) |" if "old" in runs else ""))
    print("|---|---|---|---|" + ("---|" if "old" in runs else ""))
    for name, rows in runs.items():
        med = lambda key, rows=rows: statistics.median(r[key] for r in rows)  # noqa: E731
        ratio = statistics.median(r["commit"] / r["frame"] for r in rows)
        extra = ""
        if "old" in runs:
            extra = (f" {statistics.median(o['commit'] / r['commit'] for o, r in zip(runs['old'], rows)):.2f} |"
                     if name == "new" else " |")
        print(f"| {name} | {1e3 * med('commit'):.3f} | {1e3 * med('frame'):.1f} | {ratio:.2%} |{extra}")
    for name, rows in runs.items():
        print(f"\n{name}: parts of the commit, CPU ms per frame (medians; nested parts overlap)\n")
        print("| part | ms per frame |\n|---|---|")
        for label in (*PARTS, "bare append of the same bytes"):
            if all(label in r for r in rows):
                print(f"| {label} | {1e3 * statistics.median(r[label] for r in rows):.3f} |")


if __name__ == "__main__":
    main()
