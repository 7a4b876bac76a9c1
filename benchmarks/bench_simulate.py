"""Simulator speed, side by side with LAMMPS, and the solver / step-size trade-offs.

    LD_LIBRARY_PATH=/work/venv/lib python benchmarks/bench_simulate.py [--quick] [--no-lammps] [--baseline REV]
        [--write-docs | --check-docs] [--docs PATH]

``--write-docs`` replaces table 1's block in docs/performance.md (between the
``<!-- bench_simulate:table1 -->`` markers) with the table just measured; ``--check-docs``
compares the measured contact / mean-field ratios and CG iterations with that block and
exits 1 if one drifted by more than 20 %.

Tables (medians of repeated timed chunks, after a warm-up that includes compilation):
1. µs per step and ns per particle-step, N = 1000 ... 40 000, α = 10, φ = 0.93, both
   dissipation models (durian law), the contact model under each preconditioner
   ("contact GS" symmetric Gauss–Seidel, the default; "contact 2L" two-level; "contact J"
   Jacobi; all in polyshear.solve) at the default tolerance, and
   Gauss–Seidel at 1e-4 ("GS 1e-4", the default before 0.3); per-particle cost relative
   to N = 2500 and the contact / mean-field ratio.
2. polyshear mean-field + harmonic against LAMMPS on the same relaxed N = 2500 packing
   (benchmarks/lammps_peer.py), with a check that both follow the same trajectory.
3. Projected wall time of one paper-scale run (N = 2500, strain 10, the spec's default dt).
4. Contact solve: warm start, preconditioner and tolerance, each switched alone from
   the default; 4b background drag; 4c iterations under a two-level (coarse-grid)
   preconditioner and 4d on steps where the contact set changed, and what better warm
   starts buy (both at tolerance 1e-4; ``--only warm --warm-tolerance 1e-3`` runs 4d alone at
   the default tolerance).
5. Largest stable dt per model (short runs at growing dt until UnstableError).
6. Verlet skin: pairs in the list against rebuilds.
0. With ``--baseline REV``: before / after, the package at git revision REV (exported
   to /tmp, run in subprocesses) against the working tree, interleaved round by round,
   N = 2500 and 10 000, both models, plus the harmonic system of table 2.
Packings are cached in /tmp (they are deterministic from the spec).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from polyshear import box, neighbors, packing
from polyshear.dynamics import Integrator, State, UnstableError, strain
from polyshear.spec import SimulationSpec

sys.path.insert(0, str(Path(__file__).resolve().parent))
from host import cpu_name  # noqa: E402

CACHE = Path("/tmp/polyshear_bench_packings")
DOCS = Path(__file__).resolve().parent.parent / "docs" / "performance.md"
DRIFT = 0.2  # --check-docs: largest relative change of a dimensionless column
DEFAULTS = f"dt = {SimulationSpec().dt}, tolerance {SimulationSpec().solver_tolerance:g}"


def cached_packing(spec: SimulationSpec):
    CACHE.mkdir(exist_ok=True)
    path = CACHE / f"n{spec.n}_a{spec.alpha}_phi{spec.phi}_{spec.contact_law}_s{spec.seed}.npz"
    if path.exists():
        d = np.load(path)
        return d["radii"], d["positions"], float(d["box_length"])
    start = time.perf_counter()
    radii, positions, box_length = packing.jammed_packing(spec)
    print(f"  (packed N={spec.n} {spec.contact_law} in {time.perf_counter() - start:.1f} s)", flush=True)
    np.savez(path, radii=radii, positions=positions, box_length=box_length)
    return radii, positions, box_length


def timed(run, repeats: int):
    """Median (CPU seconds of this thread, wall seconds) of ``repeats`` calls of ``run()``.

    CPU time of the thread is the figure quoted: the machine is shared, and it does not
    count the time this process waits for a core (wall time is printed beside it).
    """
    cpu, wall = [], []
    for _ in range(repeats):
        c, w = time.thread_time(), time.perf_counter()
        run()
        cpu.append(time.thread_time() - c)
        wall.append(time.perf_counter() - w)
    return float(np.median(cpu)), float(np.median(wall))


def chunk_size(integ: Integrator, state: State, seconds: float) -> int:
    """Warm up (compile) and return the number of steps that take about ``seconds``."""
    integ.advance(state, 5)
    t = time.perf_counter()
    integ.advance(state, 20)
    per_step = max((time.perf_counter() - t) / 20, 1e-7)
    return max(10, int(seconds / per_step))


def time_chunk(integ: Integrator, state: State, chunk: int):
    """(CPU s/step, wall s/step, CG iterations/step) of one chunk of steps."""
    c, w = time.thread_time(), time.perf_counter()
    integ.advance(state, chunk)
    return (time.thread_time() - c) / chunk, (time.perf_counter() - w) / chunk, integ.solver_iterations / chunk


def time_steps(integ: Integrator, state: State, seconds: float = 0.25, repeats: int = 7):
    """(CPU s/step, wall s/step, CG iterations/step): medians over chunks of about ``seconds``."""
    chunk = chunk_size(integ, state, seconds)
    return tuple(float(v) for v in np.median([time_chunk(integ, state, chunk) for _ in range(repeats)], axis=0))


CONTACT_ROWS = {"gauss-seidel": "contact GS", "two-level": "contact 2L", "jacobi": "contact J"}
PRECONDITIONER_OF_ROW = {row: p for p, row in CONTACT_ROWS.items()}
TIGHT_ROW = "GS 1e-4"  # the default preconditioner at the tolerance before 0.3 (1e-4)


def scaling_table(sizes, models=("mean-field", "contact GS", TIGHT_ROW, "contact 2L", "contact J"), rounds: int = 7):
    """Every (N, model) timed one chunk per round, round after round, so that a burst of load
    on the shared machine hits all of them alike; the ratios are medians of per-round ratios."""
    print(f"\n## 1. cost per step, alpha = 10, phi = 0.93, durian law, {DEFAULTS}; medians of {rounds} interleaved rounds")
    print(f"{'N':>7} {'model':>11} {'us/step':>10} {'(wall)':>9} {'ns/particle-step':>17} {'vs N=2500':>10}"
          f" {'contact/mf':>11} {'CG it/step':>11}")
    runs = {}
    for n in sizes:
        spec = SimulationSpec(n=n)
        radii, positions, box_length = cached_packing(spec)
        for model in models:
            changes = dict(dissipation="mean-field" if model == "mean-field" else "contact",
                           preconditioner=PRECONDITIONER_OF_ROW.get(model, spec.preconditioner))
            if model == TIGHT_ROW:
                changes["solver_tolerance"] = 1e-4
            integ = Integrator(spec.replace(**changes), radii, box_length)
            state = State.at_rest(positions)
            runs[n, model] = (integ, state, chunk_size(integ, state, 0.3 if model == "mean-field" else 0.6))
    times = {key: [] for key in runs}
    for _ in range(rounds):
        for key, (integ, state, chunk) in runs.items():
            times[key].append(time_chunk(integ, state, chunk))
    times = {key: np.array(v) for key, v in times.items()}  # (rounds, 3)
    rows = {key: tuple(float(x) for x in np.median(v, axis=0)) for key, v in times.items()}
    records = []
    for n in sizes:
        for model in models:
            sec, wall, its = rows[n, model]
            cpu = times[n, model][:, 0]
            ref = (float(np.median(cpu / n / (times[2500, model][:, 0] / 2500))) if (2500, model) in times
                   else float("nan"))
            ratio = (float(np.median(cpu / times[n, "mean-field"][:, 0]))
                     if model != "mean-field" and (n, "mean-field") in times else float("nan"))
            print(f"{n:>7} {model:>11} {sec * 1e6:>10.1f} {wall * 1e6:>9.1f} {sec / n * 1e9:>17.2f} {ref:>10.2f}"
                  f" {ratio:>11.2f} {its:>11.1f}")
            records.append(dict(n=n, model=model, us=sec * 1e6, wall=wall * 1e6, ns=sec / n * 1e9, ref=ref,
                                ratio=ratio, its=its))
    return rows, records


def table1_markdown(records, rounds: int = 7) -> str:
    """Table 1 as the Markdown that docs/performance.md holds between its markers."""
    from polyshear.version import __version__

    root = Path(__file__).resolve().parent.parent
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True).stdout
    lines = [f"Measured {time.strftime('%Y-%m-%d')} by `bench_simulate.py` (polyshear {__version__}, git"
             f" {rev.strip() or '?'}) on {cpu_name()}, alpha = 10, phi = 0.93, durian law, {DEFAULTS}; medians of {rounds}"
             " interleaved rounds.", "",
             "| N | model | µs/step | (wall) | ns/particle-step | vs N=2500 | contact/mf | CG it/step |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        ratio = f"{r['ratio']:.2f}" if np.isfinite(r["ratio"]) else "—"  # mean-field against itself
        lines.append(f"| {r['n']} | {r['model']} | {r['us']:.1f} | {r['wall']:.1f} | {r['ns']:.2f} | {r['ref']:.2f} |"
                     f" {ratio} | {r['its']:.1f} |")
    return "\n".join(lines)


def _block_span(text: str, name: str):
    start, end = f"<!-- bench_simulate:{name} -->", f"<!-- /bench_simulate:{name} -->"
    a, b = text.find(start), text.find(end)
    if a < 0 or b < a:
        raise SystemExit(f"no {start} ... {end} block in the docs")
    return a + len(start), b


def write_table1(path: Path, records) -> None:
    text = path.read_text()
    a, b = _block_span(text, "table1")
    path.write_text(text[:a] + "\n" + table1_markdown(records) + "\n" + text[b:])
    print(f"(table 1 written to {path})")


def check_table1(path: Path, records) -> int:
    """Compare the dimensionless columns with the docs' block; returns the number of drifts."""
    text = path.read_text()
    a, b = _block_span(text, "table1")
    documented = {}
    for line in text[a:b].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 8 and cells[0].isdigit():
            documented[int(cells[0]), cells[1]] = (float(cells[6].replace("—", "nan")), float(cells[7]))
    if not documented:
        print(f"{path}: table 1's block is not in the benchmark's format; run --write-docs")
        return 1
    drifts = 0
    for r in records:
        if (r["n"], r["model"]) not in documented:
            continue
        for name, got, want in zip(("contact/mf", "CG it/step"), (r["ratio"], r["its"]),
                                   documented[r["n"], r["model"]]):
            if np.isfinite(want) and abs(got - want) > DRIFT * abs(want):
                print(f"drift: N = {r['n']} {r['model']} {name}: measured {got:.2f}, documented {want:.2f}")
                drifts += 1
    print(f"(table 1 checked against {path}: {drifts} drifts)")
    return drifts


def measure_one(n: int, model: str, law: str, preconditioner: str = "gauss-seidel") -> dict:
    """One scaling-table measurement (for a subprocess running another revision's package)."""
    spec = SimulationSpec(n=n, dissipation=model, contact_law=law, preconditioner=preconditioner)
    if law == "harmonic":  # table 2's system: LAMMPS's dt (the stiffer law is unstable at the default)
        spec = spec.replace(dt=0.1)
    radii, positions, box_length = cached_packing(spec.replace(dissipation="mean-field"))
    cpu, wall, its = time_steps(Integrator(spec, radii, box_length), State.at_rest(positions),
                                seconds=0.3 if model == "mean-field" else 0.6, repeats=5)
    return {"cpu": cpu, "wall": wall, "iterations": its}


def export_revision(rev: str) -> Path:
    """The package ``polyshear`` as of git revision ``rev``, exported under /tmp (kept: numba caches there)."""
    root = Path(__file__).resolve().parent.parent
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=root, check=True, capture_output=True,
                         text=True).stdout.strip()
    target = Path(tempfile.gettempdir()) / f"polyshear_baseline_{sha}"
    if not (target / "polyshear").exists():
        target.mkdir(exist_ok=True)
        archive = subprocess.run(["git", "archive", sha, "polyshear"], cwd=root, check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(target)], input=archive, check=True)
    return target


def run_measure(n: int, model: str, law: str, package_root: Path | None, preconditioner: str = "gauss-seidel") -> dict:
    env = dict(os.environ)
    if package_root is not None:  # found before the installed (editable) package
        env["PYTHONPATH"] = str(package_root) + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, __file__, "--measure", str(n), model, law, preconditioner], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def before_after_table(rev: str, rounds: int = 3, sizes=(2500, 10_000), all_preconditioners: bool = False):
    """Each configuration timed in a fresh process per revision, before and after alternating
    within every round; the speed-up is the median of the rounds' before / after ratios."""
    root = export_revision(rev)
    print(f"\n## 0. before ({rev}) / after (working tree), alpha = 10, phi = 0.93, {DEFAULTS};"
          f" (harmonic: dt = 0.1); {rounds} interleaved rounds, each a fresh process")
    configs = [(2500, "mean-field", "harmonic", "gauss-seidel")] if 2500 in sizes else []
    for n in sizes:
        configs.append((n, "mean-field", "durian", "gauss-seidel"))
        for p in (("gauss-seidel", "two-level", "jacobi") if all_preconditioners else ("gauss-seidel",)):
            configs.append((n, "contact", "durian", p))
    results = {c: {"before": [], "after": []} for c in configs}
    for k in range(rounds):
        for config in configs:
            order = ("before", "after") if k % 2 == 0 else ("after", "before")
            for side in order:
                n, model, law, p = config
                results[config][side].append(run_measure(n, model, law, root if side == "before" else None, p))
    print(f"{'N':>7} {'model':>11} {'law':>9} {'precond.':>13} {'before us/step':>15} {'after us/step':>14}"
          f" {'before/after':>13} {'(range)':>13} {'CG it before':>13} {'CG it after':>12}")
    ratios = {}
    for config in configs:
        n, model, law, p = config
        b = results[config]["before"]
        a = results[config]["after"]
        per_round = np.array([x["cpu"] / y["cpu"] for x, y in zip(b, a)])
        ratios[config] = float(np.median(per_round))
        bi = float(np.median([r["iterations"] for r in b]))
        ai = float(np.median([r["iterations"] for r in a]))
        print(f"{n:>7} {model:>11} {law:>9} {p if model == 'contact' else '-':>13}"
              f" {np.median([r['cpu'] for r in b]) * 1e6:>15.1f} {np.median([r['cpu'] for r in a]) * 1e6:>14.1f}"
              f" {ratios[config]:>12.3f}x {per_round.min():>6.3f}-{per_round.max():.3f} {bi:>13.1f} {ai:>12.1f}")
    return root


def lammps_table(steps: int, baseline: tuple[str, Path] | None = None):
    print("\n## 2. mean-field + harmonic vs LAMMPS, N = 2500, alpha = 10, phi = 0.93, dt = 0.1, rate 1e-4")
    import lammps_peer

    spec = SimulationSpec(n=2500, dissipation="mean-field", contact_law="harmonic", dt=0.1)  # LAMMPS's dt
    radii, positions, box_length = cached_packing(spec)
    integ, state = Integrator(spec, radii, box_length), State.at_rest(positions)
    chunk = chunk_size(integ, state, 0.4)
    ours, theirs, old = [], [], []
    for _ in range(9):  # interleaved round by round, so that both see the same machine load
        ours.append(time_chunk(integ, state, chunk)[:2])
        theirs.append(lammps_peer.run_lammps(radii, positions, box_length, steps)[:2])
        if baseline is not None:
            r = run_measure(2500, "mean-field", "harmonic", baseline[1])
            old.append((r["cpu"], r["wall"]))
    ours, theirs = np.array(ours), np.array(theirs)
    a, aw = np.median(ours, axis=0)
    b, bw = np.median(theirs, axis=0)
    per_round = np.median(theirs / ours, axis=0)  # (CPU, wall): load bursts cancel within a round
    print(f"{'code':>22} {'us/step':>10} {'(wall)':>9} {'LAMMPS/this CPU':>16} {'(wall)':>7}")
    rows = [("polyshear", a, aw), ("LAMMPS", b, bw)]
    if baseline is not None:
        o, ow = np.median(old, axis=0)
        rows.insert(1, (f"polyshear {baseline[0]}", o, ow))
    for name, c, w in rows:
        print(f"{name:>22} {c * 1e6:>10.1f} {w * 1e6:>9.1f} {b / c:>15.1f}x {bw / w:>6.1f}x")
    print(f"LAMMPS / polyshear = {b / a:.1f}x (CPU), {bw / aw:.1f}x (wall); median of the 9 rounds' ratios"
          f" {per_round[0]:.1f}x (CPU), {per_round[1]:.1f}x (wall)")
    check = lammps_peer.trajectory_difference(radii, positions, box_length, 2000)
    print("same system? after 2000 steps: max |r_polyshear - r_LAMMPS| = {max_difference:.2e}, rms {rms_difference:.2e};"
          " rms nonaffine displacement {rms_nonaffine:.2e} (max {max_nonaffine:.2e}); LAMMPS tilt {lammps_tilt:.6f},"
          " polyshear offset {polyshear_offset:.6f}".format(**check))
    return a, b


def paper_run_table(rows):
    print(f"\n## 3. projected wall time of one paper-scale run (N = 2500, strain 10, rate 1e-4, {DEFAULTS})")
    spec = SimulationSpec(n=2500)
    steps = round(spec.strain / spec.strain_per_step)
    contact = CONTACT_ROWS[spec.preconditioner]  # the default's row of table 1
    for model in ("mean-field", contact):
        if (2500, model) in rows:
            sec = rows[2500, model][0]
            print(f"{model:>11}: {steps} steps x {sec * 1e6:.1f} us = {steps * sec / 60:.1f} min"
                  " (+ frames, written by the run loop)")


def solver_table(n: int):
    tol = SimulationSpec().solver_tolerance
    print(f"\n## 4. contact solve, N = {n}, alpha = 10, CG: what each choice buys (one switched at a time"
          f" from the default: warm start, Gauss–Seidel, tolerance {tol:g})")
    spec = SimulationSpec(n=n, dissipation="contact")
    radii, positions, box_length = cached_packing(spec.replace(dissipation="mean-field"))
    # start from a state already sheared a little, so that the warm start is realistic
    start = State.at_rest(positions)
    Integrator(spec, radii, box_length).advance(start, 1000)
    window = round(spec.record_every / spec.strain_per_step)  # one frame, Δγ = 0.005
    reference = None
    print(f"{'variant':>40} {'CG it/step':>11} {'us/step':>10}   rms error of the frame's nonaffine displacement")
    variants = [("tol 1e-10 (reference)", {"solver_tolerance": 1e-10}, True, True),
                (f"warm, Gauss-Seidel, tol {tol:g} (default)", {}, True, True),
                (f"cold start (w0 = 0), tol {tol:g}", {}, False, True),
                (f"two-level, tol {tol:g}", {"preconditioner": "two-level"}, True, True),
                (f"Jacobi, tol {tol:g}", {"preconditioner": "jacobi"}, True, True),
                (f"no preconditioner, tol {tol:g}", {"preconditioner": "jacobi"}, True, False)]
    variants += [(f"tol {v:g}", {"solver_tolerance": v}, True, True)
                 for v in (1e-3, 5e-4, 2e-4, 1e-4, 1e-5, 1e-6, 1e-8) if v != tol]
    for name, changes, warm, jacobi in variants:
        integ = Integrator(spec.replace(**changes), radii, box_length)
        integ.warm_start, integ.jacobi = warm, jacobi
        state = start.copy()
        cpu, _ = timed(lambda: integ.advance(state, window), 1)
        its = integ.solver_iterations / window
        moved = nonaffine_displacement(start, state, spec, box_length)
        if reference is None:
            reference = moved
            error = f"(rms |dr_NA| = {np.sqrt(np.mean(np.sum(moved**2, axis=1))):.3g})"
        else:
            rms_na = np.sqrt(np.mean(np.sum(reference**2, axis=1)))
            error = f"{np.sqrt(np.mean(np.sum((moved - reference) ** 2, axis=1))) / rms_na:.1e} of rms |dr_NA|"
        print(f"{name:>40} {its:>11.1f} {cpu / window * 1e6:>10.1f}   {error}")


def background_drag_table(n: int):
    print(f"\n## 4b. contact model, N = {n}: background drag b0/b (cost; its share of the dissipation)")
    radii, positions, box_length = cached_packing(SimulationSpec(n=n))
    print(f"{'b0/b':>8} {'CG it/step':>11} {'us/step':>10} {'b0 share of dissipated power':>30}")
    for b0 in (0.1, 0.03, 0.01, 0.003, 0.001):
        spec = SimulationSpec(n=n, dissipation="contact", background_drag=b0)
        integ = Integrator(spec, radii, box_length)
        state = State.at_rest(positions)
        integ.advance(state, 2000)
        cpu, its = time_steps(integ, state, seconds=0.4, repeats=3)[0::2]
        share = background_share(integ, state, spec)
        print(f"{b0:>8g} {its:>11.1f} {cpu * 1e6:>10.1f} {share:>30.2%}")


def sparse_system(diag, contacts):
    """The contact solve's matrix diag - adjacency as SciPy CSR (`Integrator.contact_system`)."""
    import scipy.sparse

    n = len(diag)
    adjacency = scipy.sparse.coo_matrix((np.ones(len(contacts)), (contacts[:, 0], contacts[:, 1])), shape=(n, n))
    return (scipy.sparse.diags(diag) - adjacency - adjacency.T).tocsr()


def block_index(positions, box_length: float, g: int) -> np.ndarray:
    """Index of each disk's square block on a g x g grid over the box."""
    cell = np.minimum((positions / box_length * g).astype(int), g - 1)
    return cell[:, 0] * g + cell[:, 1]


def two_level_table(sizes):
    """CG iterations (tolerance 1e-4, warm start) of the step's contact solve under Jacobi and
    under an additive two-level preconditioner D^-1 + P A_c^-1 P^T (P: square spatial blocks,
    A_c = P^T A P solved exactly), in SciPy: what a coarse grid would buy, not the kernel."""
    import scipy.linalg
    import scipy.sparse

    print("\n## 4c. contact solve: iterations with a coarse-grid (two-level) preconditioner, measured in SciPy")
    print(f"{'N':>7} {'Jacobi':>7}   two-level, block side in <R> (aggregates): iterations")
    for n in sizes:
        spec = SimulationSpec(n=n, dissipation="contact", solver_tolerance=1e-4)
        radii, positions, box_length = cached_packing(spec.replace(dissipation="mean-field"))
        state = State.at_rest(positions)
        integ = Integrator(spec, radii, box_length)
        integ.advance(state, 300)
        diag, rhs, contacts = integ.contact_system(state)
        a = sparse_system(diag, contacts)

        def pcg(precondition):
            w = state.nonaffine_velocity.copy()
            r = rhs - a @ w
            z = precondition(r)
            p, rz, goal = z.copy(), float(np.sum(r * z)), spec.solver_tolerance * np.linalg.norm(rhs)
            for it in range(1, 1000):
                q = a @ p
                step = rz / float(np.sum(p * q))
                w += step * p
                r -= step * q
                if np.linalg.norm(r) <= goal:
                    return it
                z = precondition(r)
                rz, old = float(np.sum(r * z)), rz
                p = z + rz / old * p
            return -1

        cells = []
        for side in (5.0, 8.0, 12.0, 20.0):
            g = max(1, int(box_length / side))
            block = block_index(state.positions, box_length, g)
            _, block = np.unique(block, return_inverse=True)  # empty blocks out (else A_c is singular)
            p_matrix = scipy.sparse.coo_matrix((np.ones(n), (np.arange(n), block)), shape=(n, block.max() + 1)).tocsr()
            coarse = scipy.linalg.cho_factor((p_matrix.T @ a @ p_matrix).toarray())
            its = pcg(lambda r, pm=p_matrix, c=coarse: r / diag[:, None] + pm @ scipy.linalg.cho_solve(c, pm.T @ r))
            cells.append(f"{side:g} ({p_matrix.shape[1]}): {its}")
        print(f"{n:>7} {pcg(lambda r: r / diag[:, None]):>7}   " + "; ".join(cells))


def warm_start_table(cases=((2500, 0.1, 200), (2500, 0.4, 200), (10_000, 0.4, 100)), tolerance=1e-4):
    """Where the contact solve's iterations go: steps whose contact set changed against
    steps whose did not, under better warm starts than the last w, each carrying its own
    history along one default trajectory (the package's Gauss–Seidel PCG and stopping rule;
    SciPy for the projections). A bound on what a warm start could buy, not a kernel."""
    import scipy.sparse
    import scipy.sparse.linalg

    from polyshear import solve
    from polyshear.solve import gauss_seidel

    print("\n## 4d. contact solve: CG iterations on steps with and without a change of the contact set,"
          f" by warm start (from strain 0.3, tolerance {tolerance:g}, Gauss–Seidel)")
    print(f"{'N':>6} {'dt':>4} {'changed':>8}  {'warm start':>58} {'all':>6} {'changed':>8} {'unchanged':>10}")
    # (name, changes of w to project on, block side of the coefficients or None, exact response)
    variants = (("the last w (the default)", 0, None, False),
                ("+ the A-norm-best step along its last change", 1, None, False),
                ("+ the same with one coefficient per 16 <R> block", 1, 16.0, False),
                ("+ along its last 3 changes", 3, None, False),
                ("+ that, and the exact response to new and lost contacts", 3, None, True))
    for n, dt, steps in cases:
        spec = SimulationSpec(n=n, dissipation="contact", dt=dt, solver_tolerance=tolerance)
        radii, positions, box_length = cached_packing(SimulationSpec(n=n))
        integ = Integrator(spec, radii, box_length)
        state = State.at_rest(positions)
        integ.advance(state, round(0.3 / spec.strain_per_step))
        past = [[state.nonaffine_velocity.copy()] for _ in variants]
        its = [[] for _ in variants]
        changed, own, previous = [], [], None
        space = solve.workspace("gauss-seidel", n, box_length)
        for _ in range(steps):
            diag, rhs, contacts = integ.contact_system(state)
            ci, cj = contacts[:, 0].astype(np.uint32), contacts[:, 1].astype(np.uint32)
            a = sparse_system(diag, contacts)
            change = None if previous is None else a - previous
            changed.append(change is not None and change.nnz > 0)
            previous = a
            for k, (_, history, side, exact) in enumerate(variants):
                h = past[k]
                w = h[-1].copy()
                if history and len(h) > 1:  # Galerkin: the best w_n + D c in the A-norm
                    r = rhs - a @ w
                    changes = [h[-q] - h[-q - 1] for q in range(1, min(history, len(h) - 1) + 1)]
                    g = 1 if side is None else max(1, int(box_length / side))
                    block = block_index(state.positions, box_length, g)
                    for c in range(2):
                        d = scipy.sparse.hstack([scipy.sparse.csr_matrix((v[:, c], (np.arange(n), block)),
                                                                         shape=(n, g * g)) for v in changes]).tocsc()
                        gram = (d.T @ a @ d).toarray()
                        w[:, c] += d @ np.linalg.lstsq(gram, d.T @ r[:, c], rcond=None)[0]
                if exact and changed[-1]:  # the response to -(A_n - A_{n-1}) w, solved directly
                    w += scipy.sparse.linalg.splu(a.tocsc()).solve(np.ascontiguousarray(-(change @ w)))
                its[k].append(gauss_seidel.solve_gauss_seidel(ci, cj, diag, rhs, w, space, spec.solver_tolerance,
                                                              1000))
                h.append(w)
                del h[:-5]
            integ.advance(state, 1)
            own.append(integ.solver_iterations)
        mask = np.array(changed)
        for k, (name, *_) in enumerate(variants):
            it = np.array(its[k], dtype=float)
            print(f"{n:>6} {dt:>4g} {mask.mean():>8.0%}  {name:>58} {it.mean():>6.2f} {it[mask].mean():>8.2f}"
                  f" {it[~mask].mean() if (~mask).any() else float('nan'):>10.2f}")
        print(f"{'':>20}  {'(the integrator itself)':>58} {np.mean(own):>6.2f}")


def nonaffine_displacement(start: State, end: State, spec: SimulationSpec, box_length: float) -> np.ndarray:
    """Δr_NA = Δu - Δγ·u_y(start) x̂ from unwrapped positions u (box.py), (N, 2)."""
    u0 = box.unwrap(start.positions, start.images, box_length, box.offset(strain(spec, start), box_length))
    u1 = box.unwrap(end.positions, end.images, box_length, box.offset(strain(spec, end), box_length))
    moved = u1 - u0
    moved[:, 0] -= (strain(spec, end) - strain(spec, start)) * u0[:, 1]
    return moved


def background_share(integ: Integrator, state: State, spec: SimulationSpec) -> float:
    """Fraction of the dissipated power b0 Σ w² + b Σ_contacts |Δv|² that the background drag takes."""
    w = state.nonaffine_velocity
    L = integ.box_length
    shift = box.offset(strain(spec, state), L)
    row_start, partners = neighbors.build(state.positions, integ.radii, L, shift, skin=0.0)
    i = np.repeat(np.arange(len(w)), np.diff(row_start))
    j = partners.astype(np.int64)
    dy = state.positions[i, 1] - state.positions[j, 1]
    rows = np.round(dy / L)
    dy -= rows * L
    dx = state.positions[i, 0] - state.positions[j, 0] - rows * shift
    dx -= L * np.round(dx / L)
    touching = np.hypot(dx, dy) < integ.radii[i] + integ.radii[j]
    dv = w[j] - w[i]
    dv[:, 0] -= spec.strain_rate * dy  # the affine velocity difference γ̇ (y_j - y_i)
    contacts = float(np.sum(dv[touching] ** 2))
    background = spec.background_drag * float(np.sum(w**2))
    return background / (background + contacts)


def skin_table(n: int):
    print(f"\n## 6. Verlet skin, mean-field, N = {n}: list length against rebuilds")
    radii, positions, box_length = cached_packing(SimulationSpec(n=n))
    spec = SimulationSpec(n=n, dissipation="mean-field")
    print(f"{'skin':>6} {'pairs':>7} {'builds/1000 steps':>18} {'us/step':>9}")
    for skin in (0.2, 0.35, 0.5, 0.8):
        integ = Integrator(spec, radii, box_length, skin=skin)
        state = State.at_rest(positions)
        integ.advance(state, 3000)
        pairs = len(neighbors.build(state.positions, radii, box_length,
                                    box.offset(strain(spec, state), box_length), skin)[1])
        cpu, _ = timed(lambda: integ.advance(state, 3000), 3)
        print(f"{skin:>6g} {pairs:>7} {integ.rebuilds / 3:>18.1f} {cpu / 3000 * 1e6:>9.1f}")


def stable_dt_table(n: int, steps: int):
    print(f"\n## 5. largest stable dt, N = {n}, alpha = 10, durian law ({steps} steps from a relaxed packing, rate 1e-4)")
    radii, positions, box_length = cached_packing(SimulationSpec(n=n))
    for model in ("mean-field", "contact"):
        results = []
        for dt in (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0):
            spec = SimulationSpec(n=n, dissipation=model, dt=dt, record_every=1e-4 * dt * 1000)
            integ = Integrator(spec, radii, box_length)
            state = State.at_rest(positions)
            try:
                integ.advance(state, steps)
                results.append(f"{dt:g}: ok")
            except UnstableError:
                results.append(f"{dt:g}: unstable at step {state.step}")
                break
        print(f"{model:>11}: " + "; ".join(results))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="N = 1000, 2500 only")
    parser.add_argument("--sizes", type=int, nargs="+", help="N of table 1 (default 1000 2500 10000 40000)")
    docs = parser.add_mutually_exclusive_group()
    docs.add_argument("--write-docs", action="store_true", help="write table 1 into the docs (see above)")
    docs.add_argument("--check-docs", action="store_true", help="check table 1 against the docs (see above)")
    parser.add_argument("--docs", type=Path, default=DOCS, help="the Markdown file with the table's block")
    parser.add_argument("--no-lammps", action="store_true")
    parser.add_argument("--only", choices=["scaling", "lammps", "solver", "warm", "dt", "skin"], nargs="*")
    parser.add_argument("--warm-tolerance", type=float, default=1e-4,
                        help="solver tolerance of table 4d (--only warm runs that table alone)")
    parser.add_argument("--baseline", metavar="REV", help="also time the package at this git revision (table 0)")
    parser.add_argument("--baseline-sizes", type=int, nargs="+", default=[2500, 10_000], help="N of table 0")
    parser.add_argument("--baseline-rounds", type=int, default=3, help="rounds of table 0")
    parser.add_argument("--baseline-all", action="store_true", help="table 0 under every preconditioner")
    parser.add_argument("--measure", nargs=4, metavar=("N", "MODEL", "LAW", "PRECONDITIONER"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:  # a subprocess of table 0
        print(json.dumps(measure_one(int(args.measure[0]), *args.measure[1:])))
        return
    only = set(["scaling", "lammps", "solver", "dt", "skin"] if args.only is None else args.only)
    sizes = args.sizes or ([1000, 2500] if args.quick else [1000, 2500, 10_000, 40_000])
    print(f"polyshear simulator benchmark, {time.strftime('%Y-%m-%d %H:%M')} UTC, {os.cpu_count()} cores of {cpu_name()} (1 used)")
    baseline = None
    if args.baseline:
        baseline = (args.baseline, before_after_table(args.baseline, args.baseline_rounds, args.baseline_sizes,
                                                      args.baseline_all))
    rows, records = scaling_table(sizes) if "scaling" in only else ({}, [])
    drifts = 0
    if records and args.write_docs:
        write_table1(args.docs, records)
    elif records and args.check_docs:
        drifts = check_table1(args.docs, records)
    if "lammps" in only and not args.no_lammps:
        lammps_table(steps=1000, baseline=baseline)
    if rows:
        paper_run_table(rows)
    if "solver" in only:
        solver_table(2500)
        background_drag_table(2500)
        two_level_table([1000, 2500, 10_000])
        warm_start_table(tolerance=args.warm_tolerance)
    if "warm" in only and "solver" not in only:
        warm_start_table(tolerance=args.warm_tolerance)
    if "dt" in only:
        stable_dt_table(1000, 3000)
    if "skin" in only:
        skin_table(2500)
    if drifts:
        sys.exit(1)


if __name__ == "__main__":
    main()
