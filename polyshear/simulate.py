"""The run loop: schedule, samples, resume, progress; and ``python -m polyshear simulate``.

Schedule (all in integration steps from the start of shear, strain = step ×
``spec.strain_per_step`` exactly). Shear starts from the relaxed packing at strain 0.

- *Log samples* every ``record_every`` of strain from 0 while the strain is below the
  transient: potential energy, shear stress and the energy balance only, stored as ``log_*`` so that one
  can see how long the transient lasts.
- *Frames* at steps ``spec.frame_step(k)``, k = 0 .. ``spec.n_frames`` − 1: positions,
  image counts, energy and stress, and the energy balance (input power, viscous stress,
  contact and drag dissipation, `polyshear.dissipation`). Frames enter the ``log_*`` variables too, so the log
  covers the whole run from strain 0.

Samples are committed to the partial run ``PATH.partial`` in groups, each followed by a
checkpoint of the dynamical state (positions, images, velocities, step), see
`polyshear.trajectory`. Re-running the same parameters on the same ``--out`` resumes
from the last checkpoint: the integrator's advances are deterministic and split advances
give identical bits, so the finished file equals that of an uninterrupted run bit for
bit. On completion the NetCDF4 file is written and renamed onto ``PATH`` atomically.

Before any work, everything that can be checked is checked (parameters, the output
folder by creating and removing a probe file, an existing target or partial run): bad
input raises `InputError` and leaves nothing behind. A finished target with the same
parameters is left untouched; a target or partial run with other parameters is refused
unless ``overwrite`` (the old target is then replaced only when the new one is complete;
a partial run with the same parameters is resumed either way). A file that is not a
trajectory is never replaced, ``overwrite`` or not.

Cost: samples are committed in groups, at most every ``checkpoint_every`` seconds
(default 1 s; fsync is slow on a busy disk), by a background thread while the next steps
run, and the finished file is written as they are
(`polyshear.partial.PartialRun.start_writer`); what the command costs beyond the
integrator's steps is docs/performance.md, "The simulate command"
(``benchmarks/cli_overhead.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from pathlib import Path

import numpy as np

from polyshear import trajectory
from polyshear.errors import InputError
from polyshear.spec import CONTACT_LAWS, DISSIPATIONS, PRECONDITIONERS, SimulationSpec
from polyshear.sizes import DISTRIBUTIONS

CHECKPOINT_EVERY = 1.0  # seconds of wall time between commits: fsync is slow on a busy disk


def schedule(spec: SimulationSpec) -> list[tuple[int, int]]:
    """``(step, frame)`` of every sample in order; ``frame`` is -1 for transient log samples."""
    spf, first = spec.steps_per_frame, spec.transient_steps
    samples = [(m * spf, -1) for m in range(-(-first // spf))]
    samples += [(spec.frame_step(k), k) for k in range(spec.n_frames)]
    return samples


def _physics():
    """The integrator, state type, packing builder and instability error (imported late: numba)."""
    from polyshear.dynamics import Integrator, State, UnstableError
    from polyshear.packing import jammed_packing

    return Integrator, State, jammed_packing, UnstableError


def check_output(spec: SimulationSpec, out, overwrite: bool = False) -> bool:
    """Check ``out`` before any work; True when it already holds this finished run.

    Raises `InputError` for an unwritable or missing folder, a file that is not a
    trajectory, or a target/partial run with other parameters (unless ``overwrite``).
    """
    out = Path(out)
    if out.is_file():
        try:
            finished = trajectory.is_finished(out, spec)
        except InputError as exc:
            raise InputError(f"--out {out} exists and is not a polyshear trajectory ({exc}); "
                             "remove it or choose another --out") from None
        if finished:
            return True  # nothing will be written: the folder may even be read-only
        if not overwrite:
            with trajectory.open_trajectory(out) as ds:
                diff = trajectory.first_difference(trajectory.spec_of(ds), spec) or "fewer frames"
            raise InputError(f"--out {out} holds a trajectory with other parameters (file vs asked: {diff}); "
                             "pass --overwrite to replace it")
    trajectory.check_writable_folder(out)
    partial = trajectory.PartialRun(out)
    if partial.exists():
        if not partial.is_ours():
            raise InputError(f"{partial.dir} exists and was not written by polyshear; remove it or choose another --out")
        if partial.has_spec() and not overwrite:
            recorded, version = partial.recorded()
            diff = trajectory.first_difference(recorded, spec)
            if diff is None and version != trajectory.__version__:
                diff = f"polyshear_version {version!r} vs {trajectory.__version__!r}"
            if diff:
                raise InputError(f"{partial.dir} is a partial run with other parameters (file vs asked: {diff}); "
                                 "pass --overwrite to discard it")
    return False


def run_simulation(spec: SimulationSpec, out, overwrite: bool = False, progress: bool = True,
                   checkpoint_every: float = CHECKPOINT_EVERY) -> Path:
    """Run (or resume) the simulation ``spec`` and write its trajectory to ``out``; returns the path.

    Samples are committed (with a checkpoint) at most every ``checkpoint_every`` seconds
    of wall time (0: after every sample); a kill loses the work since the last commit
    (that long, or one sample when a sample takes longer). It does not change the results.

    Raises `InputError` for bad output paths or a conflicting existing file (before any
    work), and `polyshear.dynamics.UnstableError` (an `InputError`) when the run blows up
    (the partial run is then removed: rerunning would fail identically).
    """
    out = Path(out)
    if not (isinstance(checkpoint_every, (int, float)) and 0 <= checkpoint_every < math.inf):
        raise InputError(f"checkpoint_every must be a finite number of seconds >= 0 (got {checkpoint_every})")
    check_feasible(spec)
    if check_output(spec, out, overwrite):
        _say(progress, f"{out} is already complete with these parameters; nothing to do")
        _remove_leftover(trajectory.PartialRun(out), spec)
        return out

    Integrator, State, jammed_packing, UnstableError = _physics()
    samples = schedule(spec)
    partial = trajectory.PartialRun(out)
    partial.lock()
    try:
        if check_output(spec, out, overwrite):  # finished by another process between the check and the lock
            partial.unlock()
            _remove_leftover(trajectory.PartialRun(out), spec)
            return out
        try:
            resumable = partial.has_spec() and partial.recorded() == (spec, trajectory.__version__)
        except InputError:  # damaged parameters: discarded only when asked to
            if not overwrite:
                raise
            resumable = False
        if not resumable:
            _say(progress, f"building the jammed packing (n={spec.n}, phi={spec.phi})")
            partial.start(spec, *jammed_packing(spec))
        radii, positions, box_length = partial.packing()
        checkpoint = partial.checkpoint()
        if checkpoint is None:
            first = 0
            state = State.at_rest(positions)  # the relaxed packing at strain 0
        else:
            first = int(checkpoint["next_sample"])
            state = State(positions=checkpoint["positions"], images=checkpoint["images"],
                          nonaffine_velocity=checkpoint["velocities"], step=int(checkpoint["step"]))
            _say(progress, f"resuming {out} at strain {state.step * spec.strain_per_step:.6g}")
        partial.discard_uncommitted(first)
        if first == 0:  # the finished file grows as frames are committed (a resumed run writes it at the end)
            partial.start_writer(spec, spec.n_frames)
        if progress and kernels_cold():
            _say(progress, "compiling kernels (first run only)")
        t_start, steps_start = time.perf_counter(), state.step
        integrator = Integrator(spec, radii, box_length)
        pending, last_commit = {}, time.monotonic()
        with contextlib.ExitStack() as stack:
            bar = None
            for index in range(first, len(samples)):
                step, frame = samples[index]
                # energy, stress and the energy balance in the same kernel call (one solve in the contact model)
                observed = integrator.advance(state, step - state.step, observe=True)._asdict()
                sample = dict(step=np.int64(state.step), **{k: np.float64(v) for k, v in observed.items()})
                if frame >= 0:
                    sample.update(position=state.positions.copy(), image=state.images.copy())
                pending[index] = sample
                if index == len(samples) - 1 or time.monotonic() - last_commit >= checkpoint_every:
                    # written by a background thread while the next steps run (the kernel drops the GIL)
                    partial.commit(pending, dict(positions=state.positions, images=state.images,
                                                 velocities=state.nonaffine_velocity, step=np.int64(state.step)),
                                   wait=False)
                    pending, last_commit = {}, time.monotonic()
                # the last step's strain can round one ulp past the total
                strain_now = min(state.step * spec.strain_per_step, spec.strain)
                if bar is None:  # the first step taken holds any compilation: the bar (and its ETA) starts after it
                    if state.step > steps_start or index == len(samples) - 1:
                        bar = stack.enter_context(_progress_bar(spec, strain_now, progress))
                else:
                    bar.update(strain_now - bar.n)
        frames = [i for i, (_, frame) in enumerate(samples) if frame >= 0]
        try:
            partial.finish(spec, frames, list(range(len(samples))))
        except (OSError, RuntimeError) as exc:  # netCDF4 reports a full disk as "NetCDF: HDF error"
            (partial.dir / "final.nc").unlink(missing_ok=True)  # give the space back
            raise InputError(f"could not write the finished file {out} ({exc}); every frame is kept in "
                             f"{partial.dir}: free some space and rerun the same command to finish it") from None
    except UnstableError:
        partial.remove()
        raise
    finally:
        partial.unlock()
    seconds = time.perf_counter() - t_start
    _say(progress, f"wrote {out} ({spec.n_frames} frames) in {seconds:.1f} s, "
                   f"{(state.step - steps_start) / max(seconds, 1e-9):.3g} steps/s")
    return out


def check_feasible(spec: SimulationSpec) -> None:
    """Refuse, before anything is written, a box too small for its largest disks (n too small)."""
    from polyshear import neighbors
    from polyshear.packing import random_placement

    radii, _, box_length = random_placement(spec)  # the packing's own seeded radii: cheap, no relaxation
    neighbors.check_box(radii, box_length, neighbors.DEFAULT_SKIN)


def _remove_leftover(leftover: "trajectory.PartialRun", spec: SimulationSpec) -> None:
    """Remove a partial run left beside a finished target: a kill after the final rename, or
    during the removal itself (which may already have deleted spec.json, so a folder of our
    own files without it is removed too). Never a folder another process holds locked."""
    with contextlib.suppress(InputError):  # a damaged or foreign leftover is left alone
        if not (leftover.exists() and leftover.is_ours()):
            return
        if leftover.has_spec() and leftover.recorded()[0] != spec:
            return
        leftover.lock()  # InputError if another process is running it
        leftover.remove()


def _say(enabled: bool, message: str) -> None:
    if enabled:
        print(f"polyshear: {message}", file=sys.stderr)


def kernels_cold() -> bool:
    """True when Numba's on-disk cache holds no compiled step loop (the first run compiles
    for several seconds); False when it does, or when that cannot be told."""
    try:
        from polyshear import dynamics, forces

        for kernel in (dynamics._advance_kernel, forces.system_forces_jit):
            cache = getattr(kernel, "_cache", None)
            index = cache._cache_file._load_index()  # {} when absent or stale (the source changed)
            if not index:
                return True
    except Exception:  # Numba internals, or NUMBA_DISABLE_JIT: say nothing rather than something wrong
        return False
    return False


def _progress_bar(spec: SimulationSpec, strain: float, enabled: bool):
    from tqdm.auto import tqdm  # a widget in notebooks

    return tqdm(total=spec.strain, initial=strain, disable=not enabled, file=sys.stderr,
                desc="strain", bar_format="{desc} {n:.3f}/{total:.3f} |{bar}| [{elapsed}<{remaining}]",
                dynamic_ncols=True, mininterval=0.5)  # fewer redraws than tqdm's 0.1 s: docs/performance.md


# --- command line -------------------------------------------------------------------

# (flag, SimulationSpec field, type or choices, help)
_FLAGS = [
    ("--distribution", "distribution", DISTRIBUTIONS, "radius distribution"),
    ("--alpha", "alpha", float, "R_max / R_min of the truncated exponential (>= 1)"),
    ("--n", "n", int, "number of disks"),
    ("--phi", "phi", float, "area fraction, in (0, 1); the box side follows from n and phi"),
    ("--strain-rate", "strain_rate", float, "strain rate in units of 1/tau"),
    ("--strain", "strain", float, "total strain of the run"),
    ("--record-every", "record_every", float, "strain between frames"),
    ("--transient", "transient", float, "strain before the first frame (discarded as transient)"),
    ("--dt", "dt", float, "largest integration step, in tau (the step used divides a frame evenly)"),
    ("--dissipation", "dissipation", DISSIPATIONS, "dissipation model"),
    ("--contact-law", "contact_law", CONTACT_LAWS, "contact force law"),
    ("--seed", "seed", int, "random seed of the initial packing"),
    ("--background-drag", "background_drag", float, "contact model: drag b0/b toward the imposed flow"),
    ("--solver-tolerance", "solver_tolerance", float, "contact model: relative residual of the velocity solve"),
    ("--preconditioner", "preconditioner", PRECONDITIONERS, "contact model: preconditioner of the velocity solve"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    defaults = SimulationSpec()
    for flag, field, kind, help_text in _FLAGS:
        default = getattr(defaults, field)
        flags = (flag, "--rate") if field == "strain_rate" else (flag,)  # --rate: the 0.3 name
        if isinstance(kind, tuple):
            parser.add_argument(*flags, dest=field, choices=kind, default=default, help=f"{help_text} (default {default})")
        else:
            parser.add_argument(*flags, dest=field, type=kind, default=default, metavar=kind.__name__.upper(),
                                help=f"{help_text} (default {default})")
    parser.add_argument("--out", type=Path, default=Path("trajectory.nc"), metavar="PATH.nc",
                        help="trajectory file to write; rerunning resumes an interrupted run (default trajectory.nc)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace a trajectory (or partial run) made with other parameters")
    parser.add_argument("--checkpoint-every", type=float, default=CHECKPOINT_EVERY, metavar="SECONDS",
                        help="commit frames and a resumable checkpoint at most this often; "
                             f"does not change the results (default {CHECKPOINT_EVERY:g})")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar or messages")


def run(args: argparse.Namespace) -> int:
    try:
        spec = SimulationSpec(**{field: getattr(args, field) for _, field, _, _ in _FLAGS})
    except InputError as exc:  # name the flag as well as the parameter
        flag = next((f for f, field, _, _ in sorted(_FLAGS, key=lambda x: -len(x[1])) if str(exc).startswith(field)), None)
        raise InputError(f"{flag}: {exc}" if flag else str(exc)) from None
    try:
        run_simulation(spec, args.out, overwrite=args.overwrite, progress=not args.no_progress,
                       checkpoint_every=args.checkpoint_every)
    except KeyboardInterrupt:
        print(f"polyshear: interrupted; rerun the same command to resume {args.out}", file=sys.stderr)
        return 130
    except OSError as exc:  # e.g. the disk filled up: what is committed stays resumable
        print(f"polyshear simulate: error: {exc}; rerun the same command to resume", file=sys.stderr)
        return 1
    return 0
