"""Trajectory files: global attributes, opening with validation, writing, and the
crash-safe partial run that a simulation appends to and resumes from. (About 430 lines:
the partial run is the finished file's writer and reader in pieces, and moving it to a
module of its own is the next split, as `io/` in the design sketch.)

The finished file's layout is ``data_schema/trajectory.json`` (described in
``data_schema/README.md``); the variables' ``units``/``long_name`` attributes are taken
from that schema, so the file and its schema cannot drift apart.

Arrays: ``radius`` (N,), ``position`` (frames, N, 2) float64 wrapped into [0, L)²,
``image`` (frames, N, 2) int64, per-frame ``step`` int64, ``potential_energy`` and
``shear_stress`` float64; ``strain``, ``time`` and ``le_offset`` are derived from
``step`` exactly (strain = step × strain_per_step).

Crash safety (a run may be killed with SIGKILL at any instant):

- A run in progress lives in the directory ``PATH.partial`` beside the target ``PATH``
  (`PartialRun`). Every file in it is written to a temporary name, flushed with fsync
  and moved into place with ``os.replace``, so each file is either absent or complete.
- ``packing.npz`` (radii, box side, initial positions) is written first, then
  ``spec.json`` (the parameters and polyshear version); a directory without
  ``spec.json`` holds nothing of value and is started afresh.
- Samples of the schedule are committed in groups of consecutive samples (one group
  per checkpoint interval of wall time, or one per sample), each group as one file
  ``samples-FIRST-LAST.npz``, and only then is ``checkpoint.npz`` (the dynamical state
  and the index of the next sample) replaced. A kill between the two leaves a group
  beyond the checkpoint; the resumed run deletes it (`PartialRun.discard_uncommitted`)
  and recomputes those samples bit for bit.
- The finished NetCDF4 file is written inside the partial directory, fsynced and
  renamed onto ``PATH`` in one step; only then is the partial directory removed. A
  target ``PATH`` therefore only ever exists complete.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

import netCDF4
import numpy as np
import xarray as xr

from polyshear import box, schema
from polyshear.atomic import atomic_write, fsync
from polyshear.version import __version__
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec

LENGTH_UNIT = "mean disk radius <R>"
TIME_UNIT = "tau = b <R> / k"
PARTIAL_SUFFIX = ".partial"
CHUNK_BYTES = 4 * 2**20  # target size of one compressed chunk of position/image
# optional per-sample scalars (polyshear.dissipation); files and partial runs without them stay valid
POWER_KEYS = ("input_power", "viscous_shear_stress", "dissipation_contact", "dissipation_drag")


def global_attrs(spec: SimulationSpec, box_length: float) -> dict:
    """Every parameter plus provenance, as the schema's global attributes."""
    attrs = dict(
        schema=schema.schema_tag("trajectory"),
        polyshear_version=__version__,
        Conventions="CF-1.10",
        title="polyshear sheared-packing trajectory",
        box_length=float(box_length),
        length_unit=LENGTH_UNIT,
        time_unit=TIME_UNIT,
    )
    attrs.update(spec.to_attrs())
    attrs.update(derived_attrs(spec))
    return attrs


def spec_of(ds: xr.Dataset) -> SimulationSpec:
    """The `SimulationSpec` recorded in a trajectory's attributes."""
    return SimulationSpec.from_attrs(ds.attrs)


def open_trajectory(path, chunks: dict | None = None, validate: bool = True) -> xr.Dataset:
    """Open a trajectory lazily (dask-backed) and check it against the schema and its own values.

    ``chunks`` defaults to ``{}`` (the file's own chunks); pass e.g. ``{"frame": 100}``.
    Raises `InputError` for a missing file, a file that is not NetCDF, one that does
    not follow the schema, or values that contradict each other (`polyshear.validate`).
    ``validate=False`` skips only the pass over every frame's positions and image counts,
    for trusted files; the header checks still run.

    Parameters
    ----------
    path : str or Path
        A trajectory file written by ``polyshear simulate`` (or `polyshear.synthetic`).
    chunks : dict, optional
        dask chunks (default ``{}``: the file's own).
    validate : bool
        Also check every frame's positions and image counts (default True).

    Returns
    -------
    xarray.Dataset
        The trajectory (``data_schema/trajectory.json``), dask-backed, with ``strain``,
        ``time``, ``step`` and ``radius`` as indexed coordinates and the ``ds.polyshear``
        accessor.
    """
    from polyshear import validate as values

    path = Path(path)
    if not path.is_file():
        raise InputError(values.missing_file_message(path, PARTIAL_SUFFIX))
    try:  # the stored chunks first: asking for others at open warns that they split the stored ones
        ds = xr.open_dataset(path, chunks={})
    except Exception as exc:  # netCDF4/h5py raise several types for a non-NetCDF file
        raise InputError(f"{path} is not a readable NetCDF file ({type(exc).__name__})") from None
    try:
        ds = schema.upgrade(ds, "trajectory")
        schema.validate(ds, "trajectory", source=str(path))
        values.check(ds, source=str(path), frames=validate)
    except BaseException:
        ds.close()
        raise
    out = with_indexes(ds.chunk(chunks) if chunks else ds)
    out.set_close(ds.close)  # closing what is returned closes the file
    return out


def with_indexes(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with its coordinates in memory and ``strain``, ``time``, ``step`` (and
    ``log_strain``) indexed, so that ``ds.sel(strain=0.5, method="nearest")`` works.

    ``radius`` is loaded but not indexed: radii repeat (a bidisperse packing has two).
    """
    coords = [c for c in schema.coordinate_names("trajectory") if c in ds.coords]
    ds = ds.assign_coords({c: ds[c].load() for c in coords})
    for c in coords:
        if c != "radius" and c not in ds.indexes:
            ds = ds.set_xindex(c)
    return ds


def check_whole(ds: xr.Dataset, what: str = "this analysis") -> None:
    """Raise `InputError` unless ``ds`` holds all ``n`` particles its attributes announce.

    A subset of particles changes every neighbourhood (flow fields, D2min) while the box
    and ``n`` stay those of the whole run, so its numbers would be silently different;
    select by radius in the results instead (``res.sel(radius_bin=...)``).
    """
    n = ds.attrs.get("n")
    if n is not None and ds.sizes.get("particle") != int(n):
        raise InputError(f"{what} needs all n = {int(n)} particles of the trajectory, got {ds.sizes.get('particle')}: "
                         "a subset of particles changes every neighbourhood; select radii in the results instead")


def first_difference(a: SimulationSpec, b: SimulationSpec) -> str | None:
    """``"name a vs b"`` for the first parameter where two specs differ, else None."""
    for name, value in a.to_attrs().items():
        other = getattr(b, name)
        if value != other:
            return f"{name} {value!r} vs {other!r}"
    return None


# --- the finished file -------------------------------------------------------------


def frames_per_chunk(n_particles: int, n_frames: int) -> int:
    """Frames per chunk of ``position``/``image`` in a written file (about 4 MB each)."""
    return int(min(max(n_frames, 1), max(1, CHUNK_BYTES // (16 * max(n_particles, 1)))))


def write_trajectory(path, spec: SimulationSpec, box_length: float, radii, frame_blocks, n_frames: int,
                     log: dict | None = None) -> Path:
    """Write a finished trajectory (NetCDF4, chunked by frame, zlib-compressed) to ``path``.

    ``frame_blocks`` yields dicts of consecutive frames with ``step`` (b,), ``position``
    (b, N, 2), ``image`` (b, N, 2), ``potential_energy`` (b,), ``shear_stress`` (b,);
    together exactly ``n_frames``. ``log`` optionally holds 1-D ``step``,
    ``potential_energy`` and ``shear_stress`` of the energy/stress log (transient
    included). Writes ``path`` directly; `PartialRun.finish` makes it atomic.
    """
    path = Path(path)
    radii = np.asarray(radii, dtype=np.float64)
    n = radii.shape[0]
    rules = schema.variable_rules("trajectory")
    per_chunk = frames_per_chunk(n, n_frames)
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        nc.setncatts(global_attrs(spec, box_length))
        nc.createDimension("frame", n_frames)
        nc.createDimension("particle", n)
        nc.createDimension("spatial", 2)

        coords = schema.coordinate_names("trajectory")

        def variable(name, dtype, dims, chunks=None, compress=False):
            var = nc.createVariable(name, dtype, dims, fill_value=False, chunksizes=chunks,
                                    zlib=compress, complevel=1, shuffle=compress)
            var.setncatts(rules[name]["attrs"])
            if name not in coords and name not in dims:  # CF: xarray (and others) read these as coordinates
                mine = [c for c in coords if rules[c]["dims"][0] in dims and (c != "log_strain" or log is not None)]
                if mine:
                    var.setncattr("coordinates", " ".join(mine))
            return var

        variable("spatial", str, ("spatial",))[:] = np.array(["x", "y"], dtype=object)
        variable("particle", "i8", ("particle",))[:] = np.arange(n)
        variable("frame", "i8", ("frame",))[:] = np.arange(n_frames)
        variable("radius", "f8", ("particle",))[:] = radii
        power = [(name, "f8") for name in POWER_KEYS if log is not None and name in log]
        per_frame = {name: variable(name, dtype, ("frame",), (max(n_frames, 1),))
                     for name, dtype in [("step", "i8"), ("strain", "f8"), ("time", "f8"), ("le_offset", "f8"),
                                         ("potential_energy", "f8"), ("shear_stress", "f8"), *power]}
        frame_vars = {name: variable(name, dtype, ("frame", "particle", "spatial"), (per_chunk, n, 2), compress=True)
                      for name, dtype in [("position", "f8"), ("image", "i8")]}
        start = 0
        for block in frame_blocks:
            step = np.asarray(block["step"], dtype=np.int64)
            stop = start + step.shape[0]
            if stop > n_frames:
                raise InputError(f"more than the {n_frames} frames announced were written to {path}")
            sl = slice(start, stop)
            derived = derived_columns(spec, box_length, step)
            for name in per_frame:
                per_frame[name][sl] = derived[name] if name in derived else np.asarray(block[name], dtype=np.float64)
            for name, var in frame_vars.items():
                var[sl] = np.asarray(block[name])
            start = stop
        if start != n_frames:
            raise InputError(f"only {start} of {n_frames} frames were written to {path}")
        if log is not None:
            nc.createDimension("log", len(log["step"]))
            log_strain = derived_columns(spec, box_length, np.asarray(log["step"], dtype=np.int64))["strain"]
            variable("log_strain", "f8", ("log",))[:] = log_strain
            for name in ("potential_energy", "shear_stress", *(name for name, _ in power)):
                variable(f"log_{name}", "f8", ("log",))[:] = np.asarray(log[name], dtype=np.float64)
    return path


def derived_attrs(spec: SimulationSpec) -> dict:
    """Schedule quantities that follow from the parameters, recorded for convenience."""
    return dict(dt_used=spec.dt_used, steps_per_frame=spec.steps_per_frame, transient_steps=spec.transient_steps,
                strain_per_step=spec.strain_per_step)


def derived_columns(spec: SimulationSpec, box_length: float, step: np.ndarray) -> dict:
    """``step``, ``strain``, ``time`` and ``le_offset`` for integration step counts ``step``."""
    step = np.asarray(step, dtype=np.int64)
    strain = step * spec.strain_per_step
    return dict(step=step, strain=strain, time=step * spec.dt_used,
                le_offset=box.offset_array(strain, box_length))


# --- crash-safe files ---------------------------------------------------------------


def _save_npz(path: Path, arrays: dict) -> None:
    atomic_write(path, lambda f: np.savez(f, **arrays))


def _load_npz(path: Path, keys=None) -> dict:
    try:
        with np.load(path, allow_pickle=False) as data:  # an npz member is read only when asked for
            return {k: data[k] for k in (data.files if keys is None else keys)}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:  # only a disk fault or a foreign hand gets here
        raise InputError(f"{path} is damaged ({type(exc).__name__}); remove {path.parent} to start the run again") from None


def check_writable_folder(path) -> Path:
    """Raise `InputError` unless a file can be created in the folder that will hold ``path``.

    Tries for real (a temporary file, removed at once), so a read-only filesystem or a
    folder like /proc fails here even for root.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InputError(f"--out {path} is a directory; give a file name such as {path / 'trajectory.nc'}")
    if not parent.is_dir():
        raise InputError(f"folder {parent} of --out {path} does not exist")
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f".{path.name}.", suffix=".probe")
    except OSError as exc:
        raise InputError(f"folder {parent} of --out {path} is not writable ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return path


_GROUP = re.compile(r"samples-(\d{6,})-(\d{6,})\.npz$")
_PARTIAL_ENTRY = re.compile(r"(spec\.json|packing\.npz|checkpoint\.npz|samples-\d{6,}-\d{6,}\.npz|final\.nc|\..*\.tmp(\.\w+)?)$")


class PartialRun:
    """The directory ``PATH.partial`` holding a run in progress (see the module docstring).

    Samples are numbered 0, 1, ... in schedule order; each is a dict of arrays. They are
    committed in groups of consecutive samples, one file per group. The checkpoint is a
    dict of arrays plus ``next_sample``, the number of samples committed.
    """

    FRAME_KEYS = ("step", "position", "image", "potential_energy", "shear_stress")

    def __init__(self, target) -> None:
        self.target = Path(target)
        self.dir = self.target.with_name(self.target.name + PARTIAL_SUFFIX)
        self._lock_fd: int | None = None

    # inspection
    def exists(self) -> bool:
        return self.dir.exists()

    def is_ours(self) -> bool:
        """A directory whose entries are all of the kinds this class writes."""
        return self.dir.is_dir() and all(_PARTIAL_ENTRY.match(p.name) for p in self.dir.iterdir())

    def has_spec(self) -> bool:
        return (self.dir / "spec.json").is_file()

    def recorded(self) -> tuple[SimulationSpec, str]:
        """The parameters and polyshear version the partial run was started with."""
        path = self.dir / "spec.json"
        try:
            meta = json.loads(path.read_text())
            return SimulationSpec.from_attrs(meta["spec"]), meta["polyshear_version"]
        except (OSError, ValueError, KeyError, TypeError) as exc:  # InputError is a ValueError too
            raise InputError(f"{path} is damaged ({exc}); remove {self.dir} to start the run again") from None

    def packing(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(radii, positions, box_length)`` of the initial packing."""
        data = _load_npz(self.dir / "packing.npz")
        return data["radii"], data["positions"], float(data["box_length"])

    def checkpoint(self) -> dict | None:
        path = self.dir / "checkpoint.npz"
        return _load_npz(path) if path.is_file() else None

    def groups(self) -> list[tuple[int, int, Path]]:
        """``(first, last, path)`` of every stored group of samples, in order."""
        found = ((_GROUP.match(p.name), p) for p in self.dir.iterdir())
        return sorted((int(m[1]), int(m[2]), p) for m, p in found if m)

    def samples(self, indices, keys=None) -> list[dict]:
        """Samples ``indices`` (only ``keys`` of each, if given), opening each group file once."""
        where = {}
        for first, last, path in self.groups():
            where.update({i: path for i in range(first, last + 1)})
        missing = [i for i in indices if i not in where]
        if missing:
            raise InputError(f"{self.dir} lacks sample {missing[0]}; remove it to start the run again")
        found, by_file = {}, {}
        for i in indices:
            by_file.setdefault(where[i], []).append(i)
        for path, wanted in by_file.items():
            members = _load_npz(path, [f"{i}.{k}" for i in wanted for k in keys]) if keys else _load_npz(path)
            for name, value in members.items():
                index, _, key = name.partition(".")
                found.setdefault(int(index), {})[key] = value
        return [found[i] for i in indices]

    # writing
    def lock(self) -> None:
        """Hold an exclusive lock on the directory (released when the process ends, even by SIGKILL)."""
        self.dir.mkdir(exist_ok=True)
        fd = os.open(self.dir, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise InputError(f"another process is writing {self.target} (lock on {self.dir})") from None
        self._lock_fd = fd

    def unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def start(self, spec: SimulationSpec, radii, positions, box_length: float) -> None:
        """Empty the directory and record the packing, then the parameters (in that order)."""
        (self.dir / "spec.json").unlink(missing_ok=True)  # first: a kill while emptying leaves a fresh start
        for p in self.dir.iterdir():
            p.unlink()
        _save_npz(self.dir / "packing.npz", dict(radii=np.asarray(radii, dtype=np.float64),
                                                 positions=np.asarray(positions, dtype=np.float64),
                                                 box_length=np.float64(box_length)))
        meta = dict(spec=spec.to_attrs(), polyshear_version=__version__, schema=schema.schema_tag("trajectory"))
        atomic_write(self.dir / "spec.json", lambda f: f.write(json.dumps(meta, indent=1).encode()))

    def commit(self, samples: dict[int, dict], checkpoint: dict) -> None:
        """Store consecutive samples (index → arrays) as one group, then the checkpoint that follows them."""
        first, last = min(samples), max(samples)
        if sorted(samples) != list(range(first, last + 1)):
            raise InputError(f"samples committed together must be consecutive (got {sorted(samples)})")
        arrays = {f"{i}.{key}": value for i, sample in samples.items() for key, value in sample.items()}
        _save_npz(self.dir / f"samples-{first:06d}-{last:06d}.npz", arrays)
        _save_npz(self.dir / "checkpoint.npz", {**checkpoint, "next_sample": np.int64(last + 1)})

    def discard_uncommitted(self, next_sample: int) -> None:
        """Delete groups written after the checkpoint (a kill between group and checkpoint)."""
        for first, _, path in self.groups():
            if first >= next_sample:
                path.unlink()

    def finish(self, spec: SimulationSpec, frame_samples: list[int], log_samples: list[int]) -> Path:
        """Write the finished trajectory from the committed samples, rename it onto the target, clean up.

        ``frame_samples`` are the sample indices that are frames (holding ``position`` and
        ``image``); ``log_samples`` those that enter the energy/stress log.
        """
        radii, _, box_length = self.packing()
        blocks = self._frame_blocks(frame_samples, frames_per_chunk(radii.shape[0], len(frame_samples)))
        scalars = ("step", "potential_energy", "shear_stress") + (POWER_KEYS if self._has_power() else ())
        logs = self.samples(log_samples, scalars)
        log = {k: np.array([s[k] for s in logs]) for k in scalars}
        final = self.dir / "final.nc"
        write_trajectory(final, spec, box_length, radii, blocks, len(frame_samples), log=log)
        with open(final, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(final, self.target)
        fsync(self.target.parent)
        self.remove()
        return self.target

    def _has_power(self) -> bool:
        """Whether every committed group holds the energy-balance scalars (not a run begun without them)."""
        def keys(path):
            with np.load(path, allow_pickle=False) as data:
                return set(data.files)
        return all(f"{first}.{POWER_KEYS[0]}" in keys(path) for first, _, path in self.groups())

    def _frame_blocks(self, indices: list[int], size: int):
        keys = self.FRAME_KEYS + (POWER_KEYS if self._has_power() else ())
        for start in range(0, len(indices), size):
            samples = self.samples(indices[start:start + size], keys)
            yield {k: np.stack([s[k] for s in samples]) for k in keys}

    def remove(self) -> None:
        self.unlock()
        shutil.rmtree(self.dir, ignore_errors=True)


def is_finished(path, spec: SimulationSpec) -> bool:
    """True when ``path`` is a trajectory with exactly these parameters and all its frames."""
    with open_trajectory(path) as ds:
        return spec_of(ds) == spec and ds.sizes["frame"] == spec.n_frames
