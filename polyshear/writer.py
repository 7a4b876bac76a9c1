"""The finished trajectory file: its global attributes, its derived columns, and the writer
(`TrajectoryWriter`: frames added as they arrive, in whole chunks; `write_trajectory`: all
at once). `polyshear.trajectory` re-exports all of it; layout and encodings are described
there and in ``data_schema/``.
"""

from __future__ import annotations

import functools
from pathlib import Path

import netCDF4
import numpy as np
from xarray.backends.locks import HDF5_LOCK

from polyshear import box, schema
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec
from polyshear.version import __version__

LENGTH_UNIT = "mean disk radius <R>"
TIME_UNIT = "tau = b <R> / k"
CHUNK_BYTES = 4 * 2**20  # target size of one chunk of position/image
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


# --- the finished file -------------------------------------------------------------


def frames_per_chunk(n_particles: int, n_frames: int) -> int:
    """Frames per chunk of ``position``/``image`` in a written file (about 4 MB each)."""
    return int(min(max(n_frames, 1), max(1, CHUNK_BYTES // (16 * max(n_particles, 1)))))


def write_trajectory(path, spec: SimulationSpec, box_length: float, radii, frame_blocks, n_frames: int,
                     log: dict | None = None) -> Path:
    """Write a finished trajectory (NetCDF4, chunked by frame) to ``path``.

    ``frame_blocks`` yields dicts of consecutive frames with ``step`` (b,), ``position``
    (b, N, 2), ``image`` (b, N, 2), ``potential_energy`` (b,), ``shear_stress`` (b,);
    together exactly ``n_frames``. ``log`` optionally holds 1-D ``step``,
    ``potential_energy`` and ``shear_stress`` of the energy/stress log (transient
    included). Writes ``path`` directly; `PartialRun.finish` makes it atomic. Nothing is
    compressed (module doc).
    """
    power = [name for name in POWER_KEYS if log is not None and name in log]
    writer = TrajectoryWriter(path, spec, box_length, radii, n_frames, power=bool(power), log=log is not None)
    try:
        for block in frame_blocks:
            writer.add(block)
        writer.close(log)
    finally:
        writer.abort()
    return Path(path)


def _holding_hdf5_lock(method):
    """``method`` run holding xarray's ``HDF5_LOCK`` (not reentrant: methods call only unlocked helpers)."""
    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with HDF5_LOCK:
            return method(self, *args, **kwargs)
    return locked


class TrajectoryWriter:
    """The finished file written as its frames arrive: `add` blocks of consecutive frames
    (buffered into whole chunks, so that no chunk is written twice), then
    `close` with the log. ``power``: the per-frame energy-balance variables (POWER_KEYS)
    are written too; ``log``: a log will be given to `close`.

    Every call holds xarray's ``HDF5_LOCK``, which xarray's own reads of NetCDF4 files
    hold: HDF5 is not thread-safe, and a run writes from a background thread
    (`polyshear.partial`) while other threads of the process may be reading."""

    @_holding_hdf5_lock
    def __init__(self, path, spec: SimulationSpec, box_length: float, radii, n_frames: int, power: bool = True,
                 log: bool = True):
        self._nc = None
        try:
            self._create(path, spec, box_length, radii, n_frames, power, log)
        except BaseException:  # a half-made file is closed, not left open
            self._close_file()
            raise

    def _create(self, path, spec, box_length, radii, n_frames, power, log) -> None:
        self.path, self.spec, self.box_length, self.n_frames = Path(path), spec, float(box_length), int(n_frames)
        radii = np.asarray(radii, dtype=np.float64)
        n = radii.shape[0]
        self.per_chunk = frames_per_chunk(n, n_frames)
        self.written, self._pending, self._power = 0, [], POWER_KEYS if power else ()
        self._rules, self._coords, self._log = schema.variable_rules("trajectory"), schema.coordinate_names("trajectory"), log
        self._nc = nc = netCDF4.Dataset(self.path, "w", format="NETCDF4")
        nc.setncatts(global_attrs(spec, box_length))
        nc.createDimension("frame", n_frames)
        nc.createDimension("particle", n)
        nc.createDimension("spatial", 2)
        self._variable("spatial", str, ("spatial",))[:] = np.array(["x", "y"], dtype=object)
        self._variable("particle", "i8", ("particle",))[:] = np.arange(n)
        self._variable("frame", "i8", ("frame",))[:] = np.arange(n_frames)
        self._variable("radius", "f8", ("particle",))[:] = radii
        self._per_frame = {name: self._variable(name, dtype, ("frame",), (max(n_frames, 1),))
                           for name, dtype in [("step", "i8"), ("strain", "f8"), ("time", "f8"), ("le_offset", "f8"),
                                               ("potential_energy", "f8"), ("shear_stress", "f8"),
                                               *((name, "f8") for name in self._power)]}
        self._frame_vars = {name: self._variable(name, dtype, ("frame", "particle", "spatial"), (self.per_chunk, n, 2),
                                                 compress=False)
                            for name, dtype in [("position", "f8"), ("image", "i8")]}

    def _variable(self, name, dtype, dims, chunks=None, compress=False):
        var = self._nc.createVariable(name, dtype, dims, fill_value=False, chunksizes=chunks,
                                      zlib=compress, complevel=1, shuffle=compress)
        var.setncatts(self._rules[name]["attrs"])
        if name not in self._coords and name not in dims:  # CF: xarray (and others) read these as coordinates
            mine = [c for c in self._coords if self._rules[c]["dims"][0] in dims and (c != "log_strain" or self._log)]
            if mine:
                var.setncattr("coordinates", " ".join(mine))
        return var

    @_holding_hdf5_lock
    def add(self, block: dict) -> None:
        """Frames ``block`` (dict of arrays with a leading frame axis, as `write_trajectory`'s)."""
        count = np.asarray(block["step"]).shape[0]
        if self.written + sum(b[0] for b in self._pending) + count > self.n_frames:
            raise InputError(f"more than the {self.n_frames} frames announced were written to {self.path}")
        self._pending.append((count, block))
        buffered = sum(b[0] for b in self._pending)
        if buffered >= self.per_chunk or self.written + buffered == self.n_frames:
            self._flush()

    def _flush(self, final: bool = False) -> None:
        keys = ("step", "position", "image", "potential_energy", "shear_stress", *self._power)
        joined = {k: np.concatenate([np.asarray(b[k]) for _, b in self._pending]) for k in keys}
        self._pending = []
        total = joined["step"].shape[0]
        for lo in range(0, total, self.per_chunk):  # whole chunks (the last may be the file's short one)
            hi = min(total, lo + self.per_chunk)
            if hi - lo < self.per_chunk and self.written + hi - lo < self.n_frames and not final:
                self._pending = [(total - lo, {k: v[lo:] for k, v in joined.items()})]
                return
            sl = slice(self.written, self.written + hi - lo)
            step = np.asarray(joined["step"][lo:hi], dtype=np.int64)
            derived = derived_columns(self.spec, self.box_length, step)
            for name, var in self._per_frame.items():
                var[sl] = derived[name] if name in derived else np.asarray(joined[name][lo:hi], dtype=np.float64)
            for name, var in self._frame_vars.items():
                var[sl] = joined[name][lo:hi]
            self.written += hi - lo

    @_holding_hdf5_lock
    def close(self, log: dict | None) -> None:
        """Check that every frame arrived, write the log (1-D ``step``, ``potential_energy``,
        ``shear_stress`` and the power keys, transient included) and close the file."""
        if self._pending:
            self._flush(final=True)
        if self.written != self.n_frames:
            raise InputError(f"only {self.written} of {self.n_frames} frames were written to {self.path}")
        if log is not None:
            self._nc.createDimension("log", len(log["step"]))
            log_strain = derived_columns(self.spec, self.box_length, np.asarray(log["step"], dtype=np.int64))["strain"]
            self._variable("log_strain", "f8", ("log",))[:] = log_strain
            for name in ("potential_energy", "shear_stress", *self._power):
                self._variable(f"log_{name}", "f8", ("log",))[:] = np.asarray(log[name], dtype=np.float64)
        self._close_file()

    @_holding_hdf5_lock
    def abort(self) -> None:
        """Close the file as it is (idempotent)."""
        self._close_file()

    def _close_file(self) -> None:
        if self._nc is not None:
            nc, self._nc = self._nc, None
            nc.close()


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
