"""Exports of a trajectory to formats other tools open: GSD (HOOMD-blue, freud, OVITO) and
AMBER NetCDF (MDAnalysis, cpptraj, VMD, OVITO).

    import polyshear
    ds = polyshear.open_trajectory("run.nc")
    ds.polyshear.to_gsd("run.gsd")          # or polyshear.export.to_gsd(ds, "run.gsd")
    ds.polyshear.to_amber("run.ncdf")

    python -m polyshear export run.nc --format gsd --out run.gsd

Both stream the frames (one block of a few MB in memory at a time), write atomically,
refuse to replace an existing file unless ``overwrite=True``, and record their provenance.
A subset such as ``ds.isel(frame=slice(0, 100))`` exports just those frames or particles.
The Lees–Edwards offset becomes the tilt of the least tilted periodic cell, so the
exported positions with their images (GSD) or the cell (AMBER) reproduce polyshear's
geometry exactly. Conventions: `polyshear.export.gsd_format`,
`polyshear.export.amber_format`, `polyshear.export.common`; docs/export.md.
"""

from __future__ import annotations

from pathlib import Path

from polyshear.errors import InputError
from polyshear.export.amber_format import write_amber
from polyshear.export.gsd_format import write_gsd

FORMATS = ("gsd", "amber")


def to_gsd(ds, path, overwrite: bool = False, source=None) -> Path:
    """Write a trajectory as a GSD file (HOOMD-blue's ``hoomd`` schema, 2D, tilted box).

    Parameters
    ----------
    ds : xarray.Dataset
        A polyshear trajectory (`polyshear.open_trajectory`), or a subset of its frames
        or particles.
    path : str or Path
        The ``.gsd`` file to write.
    overwrite : bool
        Replace ``path`` if it exists (default: refuse with `InputError`).
    source : str or Path, optional
        The trajectory file to name in the provenance (default: the file ``ds`` was
        opened from, if any).

    Returns
    -------
    Path
        ``path``. Needs the ``gsd`` package (``pip install gsd``).
    """
    return write_gsd(ds, path, overwrite=overwrite, source=source)


def to_amber(ds, path, overwrite: bool = False, unwrapped: bool = False, source=None) -> Path:
    """Write a trajectory as an AMBER NetCDF trajectory (NetCDF-3 64-bit offset, z = 0).

    Parameters
    ----------
    ds : xarray.Dataset
        A polyshear trajectory (`polyshear.open_trajectory`), or a subset of its frames
        or particles.
    path : str or Path
        The file to write (MDAnalysis recognises the suffixes ``.ncdf`` and ``.nc``).
    overwrite : bool
        Replace ``path`` if it exists (default: refuse with `InputError`).
    unwrapped : bool
        Write continuous (unwrapped) positions instead of positions wrapped into the
        sheared cell (the format has no image counts).
    source : str or Path, optional
        The trajectory file to name in the provenance (default: the file ``ds`` was
        opened from, if any).

    Returns
    -------
    Path
        ``path``. Lengths are in ⟨R⟩ and time in τ although the convention labels them
        "angstrom" and "picosecond" (see `polyshear.export.amber_format`).
    """
    return write_amber(ds, path, overwrite=overwrite, unwrapped=unwrapped, source=source)


def export_file(trajectory, fmt: str, out, overwrite: bool = False, unwrapped: bool = False) -> Path:
    """Export the trajectory file ``trajectory`` as ``fmt`` (``"gsd"`` or ``"amber"``) to ``out``.

    Every check (format, output path, input file) happens before anything is written.
    Raises `InputError` for an unknown format, a missing or invalid trajectory, or an
    existing ``out`` without ``overwrite``.

    Parameters
    ----------
    trajectory : str or Path
        The trajectory file.
    fmt : {"gsd", "amber"}
        The format.
    out : str or Path
        The file to write.
    overwrite : bool
        Replace ``out`` if it exists.
    unwrapped : bool
        AMBER only: continuous positions instead of wrapped ones.

    Returns
    -------
    Path
        ``out``.
    """
    from polyshear.export.common import check_target
    from polyshear.trajectory import open_trajectory

    if fmt not in FORMATS:
        raise InputError(f"unknown export format {fmt!r}; choose from {', '.join(FORMATS)}")
    if unwrapped and fmt != "amber":
        raise InputError("unwrapped positions are an AMBER option (GSD stores image counts instead)")
    check_target(out, overwrite)
    with open_trajectory(trajectory) as ds:
        if fmt == "gsd":
            return to_gsd(ds, out, overwrite=overwrite, source=trajectory)
        return to_amber(ds, out, overwrite=overwrite, unwrapped=unwrapped, source=trajectory)


__all__ = ["FORMATS", "export_file", "to_amber", "to_gsd"]
