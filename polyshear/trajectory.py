"""Trajectory files: global attributes, opening with validation.

The layout is ``data_schema/trajectory.json`` (described in ``data_schema/README.md``).
Writing, appending and resuming live here too (see `TrajectoryWriter`).
"""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from polyshear import __version__, schema
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec

LENGTH_UNIT = "mean disk radius <R>"
TIME_UNIT = "tau = b <R> / k"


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
    return attrs


def spec_of(ds: xr.Dataset) -> SimulationSpec:
    """The `SimulationSpec` recorded in a trajectory's attributes."""
    return SimulationSpec.from_attrs(ds.attrs)


def open_trajectory(path, chunks: dict | None = None) -> xr.Dataset:
    """Open a trajectory lazily (dask-backed) and check it against the schema.

    ``chunks`` defaults to ``{}`` (the file's own chunks); pass e.g. ``{"frame": 100}``.
    Raises `InputError` for a missing file, a file that is not NetCDF, or one that does
    not follow the schema.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such trajectory file: {path}")
    try:
        ds = xr.open_dataset(path, chunks={} if chunks is None else chunks)
    except Exception as exc:  # netCDF4/h5py raise several types for a non-NetCDF file
        raise InputError(f"{path} is not a readable NetCDF file ({type(exc).__name__})") from None
    schema.validate(ds, "trajectory", source=str(path))
    return ds
