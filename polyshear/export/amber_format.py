"""Trajectory → AMBER NetCDF trajectory (ConventionVersion 1.0), for MDAnalysis, cpptraj, VMD and OVITO.

Written with netCDF4 (already a dependency) in the NetCDF-3 64-bit-offset format the
convention requires, frame by frame along the unlimited ``frame`` dimension:

- global attributes ``Conventions = "AMBER"``, ``ConventionVersion = "1.0"``,
  ``program = "polyshear"``, ``programVersion``, ``application``, ``title`` and
  ``source`` (each at most 80 characters, as the convention asks), then the source
  trajectory's parameters as ``polyshear_<name>``;
- dimensions ``frame`` (unlimited), ``atom`` = N, ``spatial`` = 3, ``cell_spatial`` = 3,
  ``cell_angular`` = 3, ``label`` = 5, with the label variables ``spatial`` = "xyz",
  ``cell_spatial`` = "abc", ``cell_angular`` = "alpha", "beta", "gamma";
- ``coordinates(frame, atom, spatial)`` float32, z = 0: by default polyshear's wrapped
  positions re-wrapped in x into the sheared cell with its corner at the origin
  (y ∈ [0, L), (t/L)·y ≤ x < L + (t/L)·y), or with ``unwrapped=True`` the continuous
  positions u = (x + n_x L + n_y s, y + n_y L) (the convention has no image counts);
- ``cell_lengths(frame, cell_spatial)`` = (a, b, c) = (L, √(L² + t²), L) and
  ``cell_angles(frame, cell_angular)`` = (α, β, γ) = (90°, 90°, atan2(L, t)) in float64:
  the cell vectors are a = (L, 0, 0), b = (t, L, 0), c = (0, 0, L), with t the
  Lees–Edwards offset reduced to [−L/2, L/2) (`polyshear.export.common.tilt_offset`),
  so γ ∈ (63.4°, 116.6°]; c is arbitrary (all z are 0) and set to L;
- ``time(frame)`` float32; ``radius(atom)`` float64; per frame also ``strain``,
  ``le_offset`` (polyshear's s ∈ [0, L)) and ``step`` (float64: NetCDF-3 has no 64-bit
  integers; exact below 2⁵³).

Units. The convention fixes the unit names, and readers such as MDAnalysis refuse any
other: lengths are labelled "angstrom" and time "picosecond". The numbers are in
polyshear's units — lengths in ⟨R⟩ (1 "angstrom" = 1 mean radius), time in
τ = b⟨R⟩/k (1 "picosecond" = 1 τ); each variable says so in ``polyshear_units``, and
the global attribute ``polyshear_length_unit`` names ⟨R⟩. Convert nothing when reading.
"""

from __future__ import annotations

import math

import netCDF4
import numpy as np

from polyshear.atomic import atomic_path
from polyshear.export import common
from polyshear.version import __version__

CONVENTION = ("AMBER cell a=(L,0,0), b=(t,L,0), c=(0,0,L), t = Lees-Edwards offset reduced to [-L/2, L/2); "
              "'angstrom' = <R>, 'picosecond' = tau = b<R>/k; z = 0")
MAX_ATTR = 80  # the convention's limit on a global attribute string
_LENGTH = {"units": "angstrom", "polyshear_units": "mean disk radius <R>"}
_TIME = {"units": "picosecond", "polyshear_units": "tau = b<R>/k"}


def _short(text: str) -> str:
    return text if len(text) <= MAX_ATTR else text[:MAX_ATTR - 3] + "..."


def cell(box_length: float, tilt: float) -> tuple[list[float], list[float]]:
    """``(cell_lengths, cell_angles)`` in the convention's (a, b, c) and (α, β, γ) in degrees."""
    L = float(box_length)
    return [L, math.hypot(L, tilt), L], [90.0, 90.0, math.degrees(math.atan2(L, tilt))]


def _global_attrs(ds, record: dict) -> dict:
    full = record["source"] or "an in-memory dataset"
    name = full.rsplit("/", 1)[-1]
    attrs = dict(Conventions="AMBER", ConventionVersion="1.0", program="polyshear",
                 programVersion=_short(__version__), application="polyshear",
                 title=_short(f"polyshear export of {name}"),
                 source=full if len(full) <= MAX_ATTR else _short(name))  # the full path when it fits
    for key, value in ds.attrs.items():
        if key in ("Conventions", "title"):
            continue
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, float) or (isinstance(value, int) and -2**31 <= value < 2**31):
            attrs[f"polyshear_{key}"] = value  # NetCDF-3 has no 64-bit integers: larger ones as text
        else:
            attrs[f"polyshear_{key}"] = _short(str(value))
    attrs["polyshear_length_unit"] = "mean disk radius <R>, labelled angstrom"
    attrs["polyshear_time_unit"] = "tau = b<R>/k, labelled picosecond"
    return attrs


def write_amber(ds, path, overwrite: bool = False, unwrapped: bool = False, source=None):
    """Write trajectory ``ds`` as an AMBER NetCDF trajectory at ``path`` (module docstring); returns the path.

    ``unwrapped`` writes continuous positions instead of positions in the sheared cell.
    Frames are read and written one block at a time; the file appears only when complete
    (`polyshear.atomic.atomic_path`). Raises `InputError` if ``path`` exists and
    ``overwrite`` is false.
    """
    L = common.check_source(ds)
    path = common.check_target(path, overwrite)
    radius = np.asarray(ds["radius"].values, dtype=np.float64)
    n = radius.shape[0]
    record = common.provenance(ds, "amber", CONVENTION, source)
    record["unwrapped"] = bool(unwrapped)
    with atomic_path(path) as tmp:
        with netCDF4.Dataset(tmp, "w", format="NETCDF3_64BIT_OFFSET") as nc:
            nc.setncatts(_global_attrs(ds, record))
            nc.setncattr("polyshear_positions", "unwrapped" if unwrapped else "wrapped into the sheared cell")
            for dim, size in (("frame", None), ("atom", n), ("spatial", 3), ("cell_spatial", 3),
                              ("cell_angular", 3), ("label", 5)):
                nc.createDimension(dim, size)
            nc.createVariable("spatial", "S1", ("spatial",))[:] = np.array(list("xyz"), dtype="S1")
            nc.createVariable("cell_spatial", "S1", ("cell_spatial",))[:] = np.array(list("abc"), dtype="S1")
            labels = np.array([list(w.ljust(5)) for w in ("alpha", "beta", "gamma")], dtype="S1")
            nc.createVariable("cell_angular", "S1", ("cell_angular", "label"))[:] = labels

            def variable(name, dtype, dims, attrs):
                var = nc.createVariable(name, dtype, dims)
                var.setncatts(attrs)
                return var

            coords = variable("coordinates", "f4", ("frame", "atom", "spatial"), _LENGTH)
            lengths = variable("cell_lengths", "f8", ("frame", "cell_spatial"), _LENGTH)
            angles = variable("cell_angles", "f8", ("frame", "cell_angular"), {"units": "degree"})
            time = variable("time", "f4", ("frame",), _TIME)
            variable("radius", "f8", ("atom",), {**_LENGTH, "long_name": "disk radius"})[:] = radius
            strain = variable("strain", "f8", ("frame",), {"long_name": "total shear strain gamma", "units": "1"})
            offset = variable("le_offset", "f8", ("frame",),
                              {**_LENGTH, "long_name": "Lees-Edwards offset s = L (gamma mod 1)"})
            step = variable("step", "f8", ("frame",), {"long_name": "integration step count", "units": "1"})
            for start, block in common.frame_blocks(ds):
                b = block["step"].shape[0]
                xyz = np.zeros((b, n, 3), dtype=np.float32)
                cells = np.empty((b, 3)), np.empty((b, 3))
                for j in range(b):
                    s = float(block["le_offset"][j])
                    if unwrapped:
                        pos, img = block["position"][j], block["image"][j]
                        xyz[j, :, 0] = pos[:, 0] + img[:, 0] * L + img[:, 1] * s
                        xyz[j, :, 1] = pos[:, 1] + img[:, 1] * L
                        tilt = common.tilt_offset(s, L)
                    else:
                        pos, _, tilt = common.sheared_cell_frame(block["position"][j], block["image"][j], L, s,
                                                                 origin_shift=0.0)
                        xyz[j, :, :2] = pos
                    cells[0][j], cells[1][j] = cell(L, tilt)
                sl = slice(start, start + b)
                coords[sl] = xyz
                lengths[sl] = cells[0]
                angles[sl] = cells[1]
                time[sl] = block["time"]
                strain[sl] = block["strain"]
                offset[sl] = block["le_offset"]
                step[sl] = block["step"].astype(np.float64)
    return path
