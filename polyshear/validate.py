"""Value checks of a trajectory: what the file itself implies, checked at open.

`polyshear.schema` checks structure (dimensions, dtypes, attributes); this module checks
that the values agree with each other, and refuses with a one-line `InputError` naming
the variable and the frame. Two parts:

- `check_header` (O(frames + particles), always run, even with ``validate=False``):
  float64 radius, position, strain and le_offset (as written); at least 2 particles and 1 frame; ``box_length`` finite and > 0; the recorded
  parameters form a valid `SimulationSpec` whose ``n`` is the particle count and whose
  derived attributes (``strain_per_step``, ``steps_per_frame``, ``transient_steps``)
  are the ones recorded; radii finite and > 0, consistent with the distribution
  (bidisperse: at most 2 sizes; exponential: R_max/R_min <= alpha); φ = ΣπR²/L² to
  ``PHI_RTOL``; ``step[k] = transient_steps + k·steps_per_frame`` (frames in order,
  none missing); ``strain = step × strain_per_step`` to ``STRAIN_RTOL``;
  ``le_offset = L·(strain mod 1)`` to ``OFFSET_RTOL``·L (compared modulo L).
- `check_frames` (O(frames × particles), skipped by ``validate=False``), streamed over
  chunks of frames (a dask-backed file is read one chunk at a time): positions finite
  and inside [0, L)²; image counts below ``MAX_IMAGE``; and no image jump between
  consecutive frames: the per-frame nonaffine displacement
  Δu − Δγ·y_start x̂ of the unwrapped positions must stay below L/2. Every change of
  image counts moves a disk by a lattice vector of the sheared box, all at least L long,
  so a jump is caught whenever the true motion in one frame is below L/2 (a disk
  crossing half the box in one frame is not a plausible overdamped motion; a smaller
  move within the box cannot be told from physics by the file alone).

Cost per frame: docs/reliability.md.
"""

from __future__ import annotations

import math

import numpy as np

from polyshear.errors import InputError

PHI_RTOL = 1e-6
STRAIN_RTOL = 1e-9
OFFSET_RTOL = 1e-9
MAX_IMAGE = 2**40  # image counts beyond this lose the unwrapped position's precision
CHUNK_BYTES = 8 * 2**20  # frames read at once when the data is not dask-chunked


def check(ds, source: str = "dataset", frames: bool = True) -> None:
    """Raise `InputError` unless the trajectory's values are consistent (module docstring)."""
    header = check_header(ds, source)
    if frames:
        check_frames(ds, source, header)


def check_header(ds, source: str = "dataset") -> dict:
    """The O(frames + particles) checks; returns what `check_frames` needs."""
    from polyshear.spec import SimulationSpec

    for name in ("radius", "position", "strain", "le_offset"):  # the writer's; float32 would change results
        if ds[name].dtype != np.float64:
            raise InputError(f"{source}: variable {name} has dtype {ds[name].dtype}, expected float64")
    n, n_frames = int(ds.sizes["particle"]), int(ds.sizes["frame"])
    if n < 2:
        raise InputError(f"{source}: has {n} particle(s), a trajectory needs at least 2")
    if n_frames < 1:
        raise InputError(f"{source}: has no frames")
    L = _attr_float(ds, "box_length", source)
    if not (math.isfinite(L) and L > 0):
        raise InputError(f"{source}: attribute box_length must be finite and > 0 (got {L})")
    try:
        spec = SimulationSpec.from_attrs(ds.attrs)
    except (InputError, TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{source}: recorded parameters are invalid ({exc})") from None
    if spec.n != n:
        raise InputError(f"{source}: attribute n = {spec.n} but variable radius has {n} particles")
    for name in ("strain_per_step", "steps_per_frame", "transient_steps"):
        if name in ds.attrs and not _close(float(ds.attrs[name]), float(getattr(spec, name)), 1e-12):
            raise InputError(f"{source}: attribute {name} = {ds.attrs[name]!r} does not follow from the "
                             f"recorded parameters ({getattr(spec, name)!r})")
    radius = np.asarray(ds["radius"].values, dtype=float)
    bad = ~(np.isfinite(radius) & (radius > 0))
    if bad.any():
        p = int(np.argmax(bad))
        raise InputError(f"{source}: variable radius must be finite and > 0 (particle {p}: {radius[p]})")
    n_sizes = np.unique(radius).size
    if spec.distribution == "bidisperse" and n_sizes > 2:
        raise InputError(f"{source}: attribute distribution is 'bidisperse' but radius holds {n_sizes} sizes")
    ratio = radius.max() / radius.min()
    if spec.distribution == "exponential" and ratio > spec.alpha * (1 + 1e-9):
        raise InputError(f"{source}: variable radius spans R_max/R_min = {ratio:.6g} > attribute alpha = {spec.alpha:g}")
    phi = float(np.pi * np.sum(radius**2) / L**2)
    if not _close(phi, spec.phi, PHI_RTOL):
        raise InputError(f"{source}: attribute phi = {spec.phi:.9g} but sum(pi R^2)/box_length^2 = {phi:.9g}")
    step = _read(ds, "step", source)
    expected = spec.transient_steps + spec.steps_per_frame * np.arange(n_frames, dtype=np.int64)
    _first_bad(step != expected, "step", source,
               lambda k: f"is {step[k]}, expected transient_steps + frame x steps_per_frame = {expected[k]}")
    strain = _read(ds, "strain", source).astype(float)
    want = step * spec.strain_per_step
    _first_bad(~(np.abs(strain - want) <= STRAIN_RTOL * np.maximum(np.abs(want), 1.0)), "strain", source,
               lambda k: f"is {float(strain[k])!r}, expected step x strain_per_step = {float(want[k])!r}")
    offset = _read(ds, "le_offset", source).astype(float)
    want = L * (strain - np.floor(strain))
    miss = np.abs((offset - want + 0.5 * L) % L - 0.5 * L)  # modulo L: L(γ mod 1) may round to L or 0
    _first_bad(~((miss <= OFFSET_RTOL * L) & (offset >= 0) & (offset < L)), "le_offset", source,
               lambda k: f"is {float(offset[k])!r}, expected box_length x (strain mod 1) = {float(want[k])!r}")
    return dict(L=L, strain=strain, offset=offset)


def check_frames(ds, source: str, header: dict) -> None:
    """The O(frames × particles) checks of positions and image counts, one chunk of frames at a time."""
    L, strain, offset = header["L"], header["strain"], header["offset"]
    pos_a, img_a = ds["position"].data, ds["image"].data
    previous = None  # (unwrapped positions, strain) of the last frame of the previous chunk
    for f0, f1 in _frame_chunks(pos_a, ds.sizes["particle"]):
        pos = _read_block(pos_a, f0, f1, "position", source).astype(float, copy=False)
        img = _read_block(img_a, f0, f1, "image", source)
        # fast path: whole-array reductions; the per-particle search runs only on failure
        if not np.isfinite(pos).all():
            _first_bad_frame(~np.isfinite(pos).all(axis=-1), f0, "position", source, "is not finite")
        if not (((pos >= 0) & (pos < L)).all()):
            _first_bad_frame(~((pos >= 0) & (pos < L)).all(axis=-1), f0, "position", source,
                             f"lies outside [0, box_length = {L:.6g})^2")
        if not (np.abs(img) < MAX_IMAGE).all():
            _first_bad_frame((np.abs(img) >= MAX_IMAGE).any(axis=-1), f0, "image", source, f"exceeds {MAX_IMAGE}")
        s = offset[f0:f1, None]
        ux = pos[..., 0] + img[..., 0] * L + img[..., 1] * s
        uy = pos[..., 1] + img[..., 1] * L
        g = strain[f0:f1]
        if previous is not None:
            ux, uy = np.concatenate([previous[0][None], ux]), np.concatenate([previous[1][None], uy])
            g = np.concatenate([[previous[2]], g])
        if ux.shape[0] > 1:
            dx = ux[1:] - ux[:-1] - np.diff(g)[:, None] * uy[:-1]  # nonaffine, window-start y
            dy = uy[1:] - uy[:-1]
            ok = dx * dx + dy * dy < (0.5 * L) ** 2
            if not ok.all():
                first = f0 if previous is None else f0 - 1
                _first_bad_frame(~ok, first + 1, "image", source,
                                 f"moves the disk by more than half the box (L/2 = {L / 2:.6g}) since the previous "
                                 "frame: inconsistent image counts or positions")
        previous = (ux[-1], uy[-1], g[-1])


def _frame_chunks(data, n_particles: int):
    """(first, end) frame ranges: the dask chunks along frame, else about CHUNK_BYTES each."""
    n_frames = data.shape[0]
    chunks = getattr(data, "chunks", None)
    if chunks is not None and len(chunks) == 3:
        sizes = chunks[0]
    else:
        per = max(1, CHUNK_BYTES // (16 * max(n_particles, 1)))
        sizes = [per] * (n_frames // per) + ([n_frames % per] if n_frames % per else [])
    start = 0
    for size in sizes:
        yield start, start + size
        start += size


def _read(ds, name: str, source: str) -> np.ndarray:
    try:
        return np.asarray(ds[name].values)
    except (RuntimeError, OSError) as exc:  # netCDF4/HDF5: a damaged chunk
        raise InputError(f"{source}: variable {name} cannot be read ({exc}); the file is damaged") from None


def _read_block(data, f0: int, f1: int, name: str, source: str) -> np.ndarray:
    try:
        return np.asarray(data[f0:f1])
    except (RuntimeError, OSError) as exc:
        raise InputError(f"{source}: variable {name} cannot be read at frames {f0}-{f1 - 1} ({exc}); "
                         "the file is damaged") from None


def _first_bad(bad: np.ndarray, name: str, source: str, describe) -> None:
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"{source}: variable {name} at frame {k} {describe(k)}")


def _first_bad_frame(bad: np.ndarray, f0: int, name: str, source: str, what: str) -> None:
    """``bad`` (frames, particles): refuse naming the first bad frame and particle."""
    if bad.any():
        k, p = np.unravel_index(int(np.argmax(bad)), bad.shape)
        raise InputError(f"{source}: variable {name} at frame {f0 + int(k)} (particle {int(p)}) {what}")


def _attr_float(ds, name: str, source: str) -> float:
    try:
        return float(ds.attrs[name])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{source}: attribute {name} must be a number (got {ds.attrs.get(name)!r})") from None


def _close(a: float, b: float, rtol: float) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def check_kernel_input(pos, box_length: float, shift, radius=None, disp=None) -> None:
    """Refuse data a jitted kernel would index with: positions (..., N, 2) finite and inside
    [0, L)², offsets finite in [0, L), radii finite and > 0, displacements finite."""
    L = float(box_length)
    if not (math.isfinite(L) and L > 0):
        raise InputError(f"box_length must be finite and > 0 (got {box_length})")
    pos = np.asarray(pos)
    if pos.size and not ((pos >= 0) & (pos < L)).all():  # NaN fails both comparisons
        raise InputError(f"positions must be finite and wrapped into [0, box_length = {L:g})^2")
    shift = np.asarray(shift, dtype=float)
    if not ((shift >= 0) & (shift < L)).all():
        raise InputError(f"Lees-Edwards offsets must be finite and in [0, box_length = {L:g}) (got {shift.ravel()[:3]})")
    if radius is not None:
        radius = np.asarray(radius)
        if radius.size and not (np.isfinite(radius) & (radius > 0)).all():
            raise InputError("radii must be finite and > 0")
    if disp is not None and not np.isfinite(disp).all():
        raise InputError("displacements must be finite (a non-finite position or image count upstream)")


def missing_file_message(path, partial_suffix: str = ".partial") -> str:
    """Why ``path`` cannot be opened as a trajectory: a partial-run folder says how to finish it."""
    from pathlib import Path

    path = Path(path)
    if path.name.endswith(partial_suffix) and path.is_dir():
        target = path.with_name(path.name[: -len(partial_suffix)])
        return (f"{path} is an unfinished simulation (a partial-run folder), not a trajectory: rerun the same "
                f"'python -m polyshear simulate ... --out {target}' command to finish it, then analyze {target}")
    partial = path.with_name(path.name + partial_suffix)
    if partial.is_dir():
        return (f"no such trajectory file: {path} ({partial} holds an unfinished run: rerun the same "
                f"'python -m polyshear simulate ... --out {path}' command to finish it)")
    if path.is_dir():
        return f"{path} is a directory, not a trajectory file"
    return f"no such trajectory file: {path}"
