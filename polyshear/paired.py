"""Paired windows: what a change of the simulation settings does to the outputs, free of
sampling noise.

Two runs with different settings (dt, solver tolerance, dissipation model, ...) soon
follow different trajectories, so comparing their results mixes the settings' effect
with run-to-run scatter. Here every variant instead re-runs the same analysis windows
(strain ``options.window``) from the same recorded states: start frames spread over a
trajectory, each state's nonaffine velocity (the contact solve's warm start, not stored
in the file) taken from a tight solve (1e-12). The outputs — ⟨Δr²_NA⟩(R), ⟨A₂,far⟩(R)
and R* — are computed from each variant's windows, and the change against the
reference variant (the first) gets a paired jackknife error over the windows: a
change well above that error is the setting's bias over one window.

What it cannot see: effects that build up over many windows (a different steady state)
— those need independent runs, i.e. seeds.

`paired_windows(ds, variants)` returns a Dataset over (variant, radius_bin):
``msd``/``a2_far`` (N_variant, N_bin) with their statistical errors over these windows
``msd_error``/``a2_far_error``, their changes against the reference
``msd_change`` (relative) and ``a2_far_change`` (absolute) with ``*_change_error``,
``rstar`` and
``rstar_error`` (N_variant,), the wall ``seconds_per_window`` and ``solver_iterations``
per step of each variant, and ``unstable`` (N_variant,): "" or the message of a variant
whose run blew up (its outputs are NaN; an unstable reference is an `InputError`).
"""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
import xarray as xr

from polyshear import box
from polyshear.version import __version__
from polyshear.analysis import fits, pipeline
from polyshear.dynamics import Integrator, State, UnstableError, strain as state_strain
from polyshear.errors import InputError
from polyshear.stats import block_jackknife
from polyshear.trajectory import spec_of

# settings that would change the disks or the box rather than how they are moved
FIXED = ("distribution", "alpha", "n", "phi", "seed")
WARM_START_TOLERANCE = 1e-12


def _window_steps(spec, window: float) -> int:
    steps = window / spec.strain_per_step
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise InputError(f"window {window:g} is not a whole number of steps at dt={spec.dt:g}")
    return int(round(steps))


def _variant_specs(spec, variants: dict) -> dict:
    if not variants:
        raise InputError("paired_windows needs at least one variant")
    out = {}
    for name, changes in variants.items():
        bad = [k for k in changes if k in FIXED]
        if bad:
            raise InputError(f"variant {name!r} changes {bad[0]}: paired windows need the same disks and box")
        out[name] = spec.replace(**changes)
    return out


def _start_frames(ds, spec, specs: dict, n_windows: int, window_frames: int) -> np.ndarray:
    """Up to ``n_windows`` frames, evenly spread, from which every variant's step count is whole."""
    steps = np.asarray(ds["step"].values, dtype=np.int64)
    usable = []
    for f in range(steps.size - window_frames):
        strain = steps[f] * spec.strain_per_step
        if all(abs(strain / v.strain_per_step - round(strain / v.strain_per_step)) < 1e-6 for v in specs.values()):
            usable.append(f)
    if not usable:
        raise InputError("no recorded frame is a whole number of steps for every variant's dt")
    pick = np.linspace(0, len(usable) - 1, min(n_windows, len(usable))).round().astype(int)
    return np.asarray(usable)[np.unique(pick)]


def recorded_state(ds, frame: int, spec, tight: Integrator) -> State:
    """The state of ``frame``, its nonaffine velocity (the contact solve's warm start, not
    stored) from ``tight``, an integrator of ``spec`` at `WARM_START_TOLERANCE`."""
    state = State(np.ascontiguousarray(ds["position"][frame].values, dtype=np.float64),
                  np.ascontiguousarray(ds["image"][frame].values, dtype=np.int64),
                  np.zeros((spec.n, 2)), int(ds["step"][frame].values))
    if spec.dissipation == "contact":
        state.nonaffine_velocity[:] = tight.nonaffine_velocity(state)[0]
    return state


def variant_start(start: State, strain: float, variant) -> State:
    """A copy of ``start`` (at ``strain``) counted in the steps of ``variant``'s dt."""
    state = start.copy()
    state.step = int(round(strain / variant.strain_per_step))
    # at another dt the variant's strain can round to the other side of an integer from the
    # recorded one: its images must follow its own offset (u unchanged)
    box.advance_strain(state.images, strain, state_strain(variant, state))
    return state


def paired_windows(ds: xr.Dataset, variants: dict, n_windows: int = 30,
                   options: pipeline.AnalysisOptions | None = None, progress: bool = False) -> xr.Dataset:
    """Paired comparison of ``variants`` (name → SimulationSpec changes, e.g. dt,
    solver_tolerance, preconditioner, dissipation; the first is the reference) over ``n_windows`` windows of the
    trajectory ``ds`` (see the module docstring)."""
    options = options or pipeline.AnalysisOptions()
    if isinstance(n_windows, bool) or int(n_windows) != n_windows or n_windows < 2:
        raise InputError(f"n_windows must be a whole number >= 2 (got {n_windows!r})")
    spec = spec_of(ds)
    L = float(ds.attrs["box_length"])
    radii = np.asarray(ds["radius"].values, dtype=np.float64)
    specs = _variant_specs(spec, variants)
    window_frames = round(options.window / spec.record_every)
    if window_frames < 1 or abs(window_frames * spec.record_every - options.window) > 1e-6 * options.window:
        raise InputError(f"window {options.window:g} is not a whole multiple of record_every {spec.record_every:g}")
    steps = {name: _window_steps(v, options.window) for name, v in specs.items()}
    frames = _start_frames(ds, spec, specs, int(n_windows), window_frames)
    integrators = {name: Integrator(v, radii, L) for name, v in specs.items()}
    tight = Integrator(spec.replace(solver_tolerance=WARM_START_TOLERANCE), radii, L)
    ends = {name: ([], [], []) for name in specs}  # positions, images, strain at the window's end
    starts = ([], [], [])
    seconds = dict.fromkeys(specs, 0.0)
    unstable = {}  # variant -> message: such a variant has no outputs
    iterations = dict.fromkeys(specs, 0)
    bar = _progress(len(frames), progress)
    for f in frames:
        start = recorded_state(ds, f, spec, tight)
        strain = state_strain(spec, start)
        for lst, a in zip(starts, (start.positions, start.images, strain)):
            lst.append(a)
        for name, v in specs.items():
            if name in unstable:
                continue
            state = variant_start(start, strain, v)
            t = time.perf_counter()
            try:
                integrators[name].advance(state, steps[name])
            except UnstableError as exc:
                unstable[name] = str(exc)
                continue
            seconds[name] += time.perf_counter() - t
            iterations[name] += integrators[name].solver_iterations
            ends[name][0].append(state.positions)
            ends[name][1].append(state.images)
            ends[name][2].append(state_strain(v, state))
        bar.update(1)
    bar.close()

    window_opts = dataclasses.replace(options, stride=2, n_blocks=len(frames))
    attrs = {**ds.attrs, "record_every": options.window}
    first = next(iter(specs))
    if first in unstable:
        raise InputError(f"the reference variant {first!r} is unstable: {unstable[first]}")
    accs, results = {}, {}
    for name in (n for n in specs if n not in unstable):
        accs[name] = pipeline.accumulate(_pairs_dataset(starts, ends[name], radii, L, options.window, attrs), window_opts)
        results[name] = pipeline.results_dataset(accs[name], window_opts, attrs)
    return _compare(specs, variants, accs, results, window_opts, frames, seconds, iterations, steps, ds, unstable)


def _pairs_dataset(starts, ends, radii, L, window, attrs) -> xr.Dataset:
    """Frames (start_0, end_0, start_1, end_1, ...) with a bookkeeping strain that puts
    each pair one window apart; offsets are those of the true strains, an end's its run's
    own (start + window can round below an integer the run's own strain reached, and its
    images were counted with that strain's offset)."""
    pos0, img0, strain0 = starts
    k = len(strain0)
    position = np.empty((2 * k, len(radii), 2))
    image = np.empty((2 * k, len(radii), 2), dtype=np.int64)
    offset = np.empty(2 * k)
    position[0::2], position[1::2] = np.array(pos0), np.array(ends[0])
    image[0::2], image[1::2] = np.array(img0), np.array(ends[1])
    offset[0::2] = [box.offset(s, L) for s in strain0]
    offset[1::2] = [box.offset(s, L) for s in ends[2]]
    return xr.Dataset({"position": (("frame", "particle", "spatial"), position),
                       "image": (("frame", "particle", "spatial"), image),
                       "le_offset": ("frame", offset), "strain": ("frame", np.arange(2 * k) * window),
                       "radius": ("particle", radii)}, attrs=attrs)


def _compare(specs, variants, accs, results, opts, frames, seconds, iterations, steps, ds, unstable) -> xr.Dataset:
    names = list(specs)
    ref_name = names[0]
    ref = results[ref_name]
    ref_acc = accs[ref_name]
    n_named = len(ref_acc["ranges"])
    r_edges = opts.grid.r_edges
    r_c = 0.5 * (r_edges[1:] + r_edges[:-1])
    ref_radius = np.concatenate([ref["reference_radius_mean"].values, ref["radius_mean"].values])

    def far(t):
        return fits.far_field(fits.fit_a2(t)[0], r_c, ref_radius, opts.far_offset, opts.far_max)[0][n_named:]

    def msd(t):
        return fits.bin_means(t)[..., 0]

    def paired(stat, key, name):
        a, b = accs[name]["sums"][key], ref_acc["sums"][key]
        return block_jackknife(lambda t: stat(t[0], t[1]), np.stack([a.sum(0), b.sum(0)]), np.stack([a, b], 1))

    rows = {k: [] for k in ("msd", "msd_error", "a2_far", "a2_far_error", "msd_change", "msd_change_error", "a2_far_change",
                            "a2_far_change_error")}
    for name in names:
        if name in unstable:
            for row in rows.values():
                row.append(np.full(ref["msd"].shape, np.nan))
            continue
        r = results[name]
        rows["msd"].append(r["msd"].values)
        rows["msd_error"].append(r["msd_error"].values)
        rows["a2_far"].append(r["a2_far"].values)
        rows["a2_far_error"].append(r["a2_far_error"].values)
        with np.errstate(invalid="ignore", divide="ignore"):
            d, e = paired(lambda x, y: msd(x) / msd(y) - 1.0, "msd", name)
        rows["msd_change"].append(d)
        rows["msd_change_error"].append(e)
        d, e = paired(lambda x, y: far(x) - far(y), "polar", name)
        rows["a2_far_change"].append(d)
        rows["a2_far_change_error"].append(e)
    per_bin = ("variant", "radius_bin")
    data = {k: (per_bin, np.array(v)) for k, v in rows.items()}
    data["radius_mean"] = ("radius_bin", ref["radius_mean"].values)
    data["rstar"] = ("variant", np.array([float(results[n]["rstar"]) if n in results else np.nan for n in names]))
    data["rstar_error"] = ("variant", np.array([float(results[n]["rstar_error"]) if n in results else np.nan
                                                for n in names]))
    data["unstable"] = ("variant", np.array([unstable.get(n, "") for n in names]))
    data["seconds_per_window"] = ("variant", np.array([np.nan if n in unstable else seconds[n] / len(frames)
                                                       for n in names]))
    data["solver_iterations"] = ("variant", np.array([np.nan if n in unstable else
                                                      iterations[n] / (len(frames) * steps[n]) for n in names]))
    data["changes"] = ("variant", np.array([json.dumps(dict(variants[n]), sort_keys=True) for n in names]))
    attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float, np.integer, np.floating))}
    attrs.update(reference=ref_name, n_windows=len(frames), window=float(opts.window),
                 start_frames=json.dumps([int(f) for f in frames]), paired_version=__version__,
                 warm_start_tolerance=WARM_START_TOLERANCE)
    return xr.Dataset(data, coords={"variant": names}, attrs=attrs)


def _progress(total: int, enabled: bool):
    if enabled:
        from tqdm import tqdm

        return tqdm(total=total, desc="paired windows", unit="window")

    class _Quiet:
        def update(self, n):
            pass

        def close(self):
            pass

    return _Quiet()
