"""The ``ds.polyshear`` accessor: one-line forwards to the plain functions (no state).

    import polyshear
    ds = polyshear.open_trajectory("run.nc")
    na = ds.polyshear.nonaffine(window=0.01)
    res = ds.polyshear.analyze(reference_ranges=((2.0, 2.8),))
    ds.polyshear.to_gsd("run.gsd")
"""

from __future__ import annotations

import xarray as xr

from polyshear.analysis import run as _run
from polyshear.analysis import d2min as _d2min
from polyshear.analysis import nonaffine as _nonaffine
from polyshear import export as _export


@xr.register_dataset_accessor("polyshear")
class PolyshearAccessor:
    def __init__(self, ds: xr.Dataset):
        self._ds = ds

    def unwrapped(self) -> xr.DataArray:
        """`polyshear.analysis.nonaffine.unwrapped_positions`."""
        return _nonaffine.unwrapped_positions(self._ds)

    def nonaffine(self, window=_nonaffine.DEFAULT_WINDOW, affine_y="start", stride=None) -> xr.DataArray:
        """`polyshear.analysis.nonaffine.nonaffine_displacement`."""
        return _nonaffine.nonaffine_displacement(self._ds, window, affine_y, stride)

    def d2min(self, window=_nonaffine.DEFAULT_WINDOW, factor=_d2min.DEFAULT_FACTOR, stride=None) -> xr.DataArray:
        """`polyshear.analysis.d2min.d2min_windows`."""
        return _d2min.d2min_windows(self._ds, window, factor, stride)

    def analyze(self, options=None, progress=False, num_workers=None, **changes) -> xr.Dataset:
        """`polyshear.analysis.run.analyze`."""
        return _run.analyze(self._ds, options, progress=progress, num_workers=num_workers, **changes)

    def to_gsd(self, path, overwrite=False, source=None):
        """Write this trajectory as a GSD file (HOOMD-blue's schema: 2D, Lees–Edwards offset as the box tilt).

        Parameters
        ----------
        path : str or Path
            The ``.gsd`` file to write.
        overwrite : bool
            Replace ``path`` if it exists (default: refuse with `polyshear.InputError`).
        source : str or Path, optional
            The trajectory file named in the provenance (default: the file this Dataset
            was opened from).

        Returns
        -------
        Path
            ``path``. One GSD frame per frame: box [L, L, 0, xy, 0, 0] with xy ∈ [−0.5, 0.5),
            positions centred on the origin, images, diameters 2R (docs/export.md,
            `polyshear.export.gsd_format`). Needs the ``gsd`` package.
        """
        return _export.to_gsd(self._ds, path, overwrite=overwrite, source=source)

    def to_amber(self, path, overwrite=False, unwrapped=False, source=None):
        """Write this trajectory as an AMBER NetCDF trajectory (MDAnalysis, cpptraj, OVITO).

        Parameters
        ----------
        path : str or Path
            The file to write (``.ncdf`` or ``.nc`` for MDAnalysis to recognise it).
        overwrite : bool
            Replace ``path`` if it exists (default: refuse with `polyshear.InputError`).
        unwrapped : bool
            Continuous positions instead of positions wrapped into the sheared cell.
        source : str or Path, optional
            The trajectory file named in the provenance (default: the file this Dataset
            was opened from).

        Returns
        -------
        Path
            ``path``. z = 0, the sheared cell in ``cell_lengths``/``cell_angles``, a
            ``radius`` per atom; lengths in ⟨R⟩ and time in τ under the convention's labels
            "angstrom" and "picosecond" (docs/export.md, `polyshear.export.amber_format`).
        """
        return _export.to_amber(self._ds, path, overwrite=overwrite, unwrapped=unwrapped, source=source)
