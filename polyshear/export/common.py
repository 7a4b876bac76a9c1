"""What every export shares: the sheared cell, frame blocks read lazily, the target check
and the provenance record.

The sheared cell. polyshear stores positions wrapped into the square [0, L)² with the
Lees–Edwards offset s = L·(γ mod 1) ∈ [0, L) and images (n_x, n_y) such that the
unwrapped position is u = (x + n_x L + n_y s, y + n_y L) (`polyshear.box`). The same
periodic lattice is spanned by the cell vectors a₁ = (L, 0), a₂ = (t, L) for any t ≡ s
(mod L). The exports use the least tilted cell, t ∈ [−L/2, L/2) (`tilt_offset`), the
range LAMMPS and HOOMD keep a sheared box in; t jumps by −L when γ passes a half
integer, and the images absorb the jump so that unwrapped positions stay continuous.

`sheared_cell_frame` re-expresses one frame in that cell with its origin shifted by
(−c, −c): positions inside the parallelogram

    y' ∈ [−c, L − c),   x' ∈ [−c + (t/L)·y', −c + L + (t/L)·y'),

and images (i_x, i_y) with x' + i_x L + i_y t = u_x − c and y' + i_y L = u_y − c
exactly (integers, so no precision is lost at any strain). c = L/2 gives HOOMD's box,
centred on the origin; c = 0 the AMBER cell, whose origin is the corner (0, 0).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

from polyshear.errors import InputError
from polyshear.version import __version__

BLOCK_BYTES = 4 * 2**20  # frames read from the source at a time: about this many bytes of positions
NEEDED = ("position", "image", "radius", "le_offset", "step", "strain", "time")


def tilt_offset(le_offset: float, box_length: float) -> float:
    """The cell tilt t ∈ [−L/2, L/2) congruent to the offset s (mod L)."""
    s = float(le_offset) - box_length * math.floor(float(le_offset) / box_length)
    return s - box_length if s >= 0.5 * box_length else s


def sheared_cell_frame(position, image, box_length: float, le_offset: float, origin_shift: float):
    """One frame in the least tilted cell (module docstring): ``(positions, images, tilt)``.

    ``position`` (N, 2) wrapped into [0, L)² and ``image`` (N, 2) as in the trajectory;
    ``origin_shift`` is c. Returns float64 positions (N, 2), int64 images (N, 2) and t.
    """
    L = float(box_length)
    s = float(le_offset)
    t = tilt_offset(s, L)
    m = round((s - t) / L)  # s = t + m L; n_y s = n_y t + n_y m L goes into i_x
    pos = np.asarray(position, dtype=np.float64)
    img = np.asarray(image, dtype=np.int64)
    x = pos[:, 0] - origin_shift
    y = pos[:, 1] - origin_shift
    row_start = -origin_shift + (t / L) * y
    k = np.floor((x - row_start) / L)
    x = x - k * L
    over = x >= row_start + L  # rounding at the row's upper edge
    x[over] -= L
    k[over] += 1
    under = x < row_start
    x[under] += L
    k[under] -= 1
    # a row edge that rounding makes unreachable from both sides (x = 0 below an edge at 1e-38):
    # clamp, a move within rounding of the exact position
    x = np.minimum(np.maximum(x, row_start), np.nextafter(row_start + L, -np.inf))
    i_x = img[:, 0] + m * img[:, 1] + k.astype(np.int64)
    return np.stack([x, y], axis=1), np.stack([i_x, img[:, 1]], axis=1), t


def check_source(ds: xr.Dataset) -> float:
    """Raise `InputError` unless ``ds`` holds what an export needs; return the box side L."""
    missing = [name for name in NEEDED if name not in ds.variables]
    if missing or "box_length" not in ds.attrs:
        what = f"variable {missing[0]!r}" if missing else "global attribute 'box_length'"
        raise InputError(f"not a polyshear trajectory: no {what}")
    if ds.sizes.get("frame", 0) == 0 or ds.sizes.get("particle", 0) == 0:
        raise InputError("nothing to export: the trajectory has no frames or no particles")
    L = float(ds.attrs["box_length"])
    if not (math.isfinite(L) and L > 0):
        raise InputError(f"box_length must be a positive number (got {ds.attrs['box_length']!r})")
    return L


def check_target(path, overwrite: bool) -> Path:
    """Raise `InputError` for a target that is a folder, in a missing folder, or exists without ``overwrite``."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"output {path} is a directory; give a file name")
    if not path.parent.is_dir():
        raise InputError(f"output folder {path.parent} does not exist")
    if path.exists() and not overwrite:
        raise InputError(f"output {path} exists; pass overwrite=True (--overwrite) to replace it")
    return path


def frame_blocks(ds: xr.Dataset):
    """Yield ``(first_frame, block)`` with NumPy arrays of consecutive frames, a few MB at a time.

    ``block`` holds ``position`` and ``image`` (b, N, 2) and ``le_offset``, ``step``,
    ``strain``, ``time`` (b,): only one block is in memory at once.
    """
    n_frames, n = ds.sizes["frame"], ds.sizes["particle"]
    size = max(1, BLOCK_BYTES // (16 * n))
    position = ds["position"].transpose("frame", "particle", "spatial")
    image = ds["image"].transpose("frame", "particle", "spatial")
    for start in range(0, n_frames, size):
        sl = slice(start, min(start + size, n_frames))
        block = {"position": np.asarray(position[sl].values, dtype=np.float64),
                 "image": np.asarray(image[sl].values, dtype=np.int64)}
        for name in ("le_offset", "step", "strain", "time"):
            block[name] = np.asarray(ds[name][sl].values)
        if not np.all(np.isfinite(block["position"])):
            raise InputError(f"frames {sl.start}-{sl.stop - 1} hold a position that is not finite")
        yield start, block


def source_name(ds: xr.Dataset, source=None) -> str | None:
    """The file the Dataset was read from (``source``, else xarray's ``encoding['source']``)."""
    found = source if source is not None else ds.encoding.get("source")
    return None if found is None else str(Path(found).resolve())


def provenance(ds: xr.Dataset, fmt: str, convention: str, source=None) -> dict:
    """What made an export: program, version, source file, its parameters and the convention used."""
    params = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in ds.attrs.items()}
    return dict(program="polyshear", polyshear_version=__version__, format=fmt, source=source_name(ds, source),
                frames=int(ds.sizes["frame"]), particles=int(ds.sizes["particle"]),
                convention=convention, source_attributes=json.loads(json.dumps(params, default=str)))
