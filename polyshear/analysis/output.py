"""Where ``analyze`` writes: checks before any work, and write errors as one line.

Rules (each refusal is an `InputError`, so exit status 2 and nothing written):

- ``--out`` is never one of the inputs (compared as files, so a link or another
  spelling of the same path is caught);
- only a regular file is ever replaced, and only a polyshear results file (global
  attribute ``schema`` = the results schema's tag), and only with ``overwrite``: a
  trajectory, any other file, a directory, a FIFO, a device node or a symbolic link is
  refused;
- the temporary file beside the target is created first (`results_file`), so a folder
  that does not exist or cannot be written, a name too long for the filesystem or a
  full folder fails before the analysis, not after it;
- errors while writing (a full disk) are one line and leave the old file as it was.

`check_memory` bounds the flow-field accumulators, which grow with the grid and the
number of chunks and would otherwise be allocated without limit (``--n-r 10000000``).
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path

from polyshear import schema
from polyshear.atomic import atomic_path
from polyshear.errors import InputError

MAX_ACCUMULATOR_BYTES = 2**30  # flow-field sums held at once (every chunk's part plus the block sums)


def check_output(out, inputs, overwrite: bool = False) -> Path:
    """Raise `InputError` unless ``out`` may be written (module docstring); returns it as a Path."""
    if str(out).strip() == "":
        raise InputError("--out is empty; give a results file name such as results.nc")
    out = Path(out)
    if out.name in ("", ".", ".."):
        raise InputError(f"--out {out} is a directory; give a file name such as {out / 'results.nc'}")
    for path in inputs:
        if _same_file(out, Path(path)):
            raise InputError(f"--out {out} is the input trajectory {path}; choose another name")
    parent = out.parent
    if not parent.is_dir():
        raise InputError(f"output folder {parent} does not exist")
    try:
        st = os.lstat(out)
    except FileNotFoundError:
        return out
    except OSError as exc:
        raise InputError(f"--out {out} cannot be examined ({exc.strerror})") from None
    if stat.S_ISLNK(st.st_mode):
        raise InputError(f"--out {out} is a symbolic link; only regular files are replaced")
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"--out {out} is a directory; give a file name such as {out / 'results.nc'}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"--out {out} exists and is not a regular file (a device, FIFO or socket); "
                         "it is never replaced")
    if not is_results_file(out):
        raise InputError(f"--out {out} exists and is not a polyshear results file; it is never replaced")
    if not overwrite:
        raise InputError(f"--out {out} already holds results; pass --overwrite to replace it")
    return out


def is_results_file(path) -> bool:
    """True when ``path`` is a NetCDF file whose ``schema`` attribute is the results schema's tag."""
    import netCDF4

    try:
        with netCDF4.Dataset(path, "r") as nc:
            return getattr(nc, "schema", None) == schema.schema_tag("results")
    except Exception:  # noqa: BLE001  netCDF4 raises OSError, RuntimeError, ... for foreign files
        return False


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # either does not exist
        return os.path.abspath(a) == os.path.abspath(b)


@contextlib.contextmanager
def results_file(out: Path):
    """The temporary file that becomes ``out`` (created now); errors creating or moving it are one line."""
    stack = contextlib.ExitStack()
    try:
        tmp = stack.enter_context(atomic_path(out))
    except OSError as exc:
        raise InputError(_describe(exc, out, "create a temporary file beside")) from None
    try:
        with stack:
            yield tmp
            _refuse_non_regular(out)  # something may have appeared at out during the analysis
    except OSError as exc:  # fsync or rename at the end
        raise InputError(_describe(exc, out, "move the results onto")) from None


def write(res, tmp: Path, out: Path) -> None:
    """``res.to_netcdf(tmp)``; a full disk or other write error becomes one line."""
    try:
        res.to_netcdf(tmp)
    except (OSError, RuntimeError) as exc:  # netCDF4 reports HDF5 write failures as RuntimeError
        raise InputError(_describe(exc, out, "write")) from None


@contextlib.contextmanager
def reading(path):
    """Turn a read error of the trajectory during the analysis (a damaged chunk) into one line."""
    try:
        yield
    except RuntimeError as exc:
        if "NetCDF" not in str(exc) and "HDF" not in str(exc):
            raise
        raise InputError(f"{path} cannot be read ({exc}); the file is damaged") from None
    except OSError as exc:
        raise InputError(f"{path} cannot be read ({exc.strerror or exc}); the file is damaged") from None


def _refuse_non_regular(out: Path) -> None:
    try:
        st = os.lstat(out)
    except FileNotFoundError:
        return
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"--out {out} became something other than a regular file during the analysis; not replaced")


def _describe(exc: Exception, out: Path, action: str) -> str:
    code = getattr(exc, "errno", None)
    reason = getattr(exc, "strerror", None) or str(exc)
    if code == errno.ENAMETOOLONG:
        reason = f"{reason}: the temporary name .{out.name}.XXXXXXXX.tmp{out.suffix} must fit the filesystem's limit"
    elif code == errno.ENOSPC or "HDF error" in str(exc):
        reason = f"{reason}; is the disk full?"
    return f"cannot {action} --out {out} ({reason}); nothing was replaced"


def check_memory(ds, options) -> None:
    """Refuse a grid whose accumulators would exceed ``MAX_ACCUMULATOR_BYTES``.

    Every chunk task returns its own sums, (C · n_r · n_theta + C_named · n_xy²) × 3
    float64 with C the reference classes (named ranges plus radius bins), and all parts
    are held until they are added into the per-block sums.
    """
    import numpy as np

    from polyshear.analysis import nonaffine, pipeline

    grid = options.grid
    sizes = [grid.n_r, grid.n_theta, grid.n_xy]
    if not all(isinstance(v, (int, np.integer)) and v >= 1 for v in sizes):
        return  # FieldGrid.check names the bad one
    bins = options.radius_bins
    n_bins = int(bins) if np.ndim(bins) == 0 else max(len(bins) - 1, 0)
    n_named = 2 if options.reference_ranges is None else len(options.reference_ranges)
    starts, _ = nonaffine.window_frames(ds.sizes["frame"], float(ds.attrs["record_every"]), options.window,
                                        options.stride)
    n_chunks = len(pipeline.plan_chunks(starts.size, options.n_blocks,
                                        pipeline.windows_per_task(options.chunk_windows, ds.sizes["particle"])))
    cells = (n_named + n_bins) * grid.n_r * grid.n_theta + n_named * grid.n_xy**2
    need = (n_chunks + min(options.n_blocks, starts.size)) * cells * 3 * 8
    if need > MAX_ACCUMULATOR_BYTES:
        raise InputError(f"the flow-field grid needs {need / 2**30:.3g} GiB of accumulators "
                         f"(n_r {grid.n_r} x n_theta {grid.n_theta}, n_xy {grid.n_xy}, {n_named + n_bins} classes, "
                         f"{n_chunks} chunks), over the bound of {MAX_ACCUMULATOR_BYTES / 2**30:g} GiB: use fewer bins "
                         "or larger --chunk")
