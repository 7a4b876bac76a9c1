"""Trajectory files: global attributes, opening with validation, and writing the finished
file. The crash-safe partial run a simulation appends to and resumes from is
`polyshear.partial` (``PartialRun`` is re-exported here for existing callers).

The finished file's layout is ``data_schema/trajectory.json`` (described in
``data_schema/README.md``); the variables' ``units``/``long_name`` attributes are taken
from that schema, so the file and its schema cannot drift apart.

Arrays: ``radius`` (N,), ``position`` (frames, N, 2) float64 wrapped into [0, L)²,
``image`` (frames, N, 2) int64, per-frame ``step`` int64, ``potential_energy`` and
``shear_stress`` float64; ``strain``, ``time`` and ``le_offset`` are derived from
``step`` exactly (strain = step × strain_per_step). ``position`` and ``image`` are stored
raw, in chunks of whole frames: compressing them cost about a fifth of a mean-field run's
time (docs/performance.md, "The simulate command"); ``nccopy -d 1`` compresses a finished
file for storage, and `open_trajectory` reads either.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import xarray as xr

from polyshear import schema
from polyshear.errors import InputError
from polyshear.partial import PARTIAL_SUFFIX, PartialRun, _load_npz, _save_npz  # noqa: F401 (re-exported)
from polyshear.spec import SimulationSpec
from polyshear.version import __version__  # noqa: F401 (re-exported)
from polyshear.writer import (CHUNK_BYTES, LENGTH_UNIT, POWER_KEYS, TIME_UNIT, TrajectoryWriter,  # noqa: F401
                              derived_attrs, derived_columns, frames_per_chunk, global_attrs, write_trajectory)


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


# --- the output folder ----------------------------------------------------------------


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


def is_finished(path, spec: SimulationSpec) -> bool:
    """True when ``path`` is a trajectory with exactly these parameters and all its frames."""
    with open_trajectory(path) as ds:
        return spec_of(ds) == spec and ds.sizes["frame"] == spec.n_frames
