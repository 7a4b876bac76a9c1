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
        """D²_min(window, particle) of every window (`polyshear.analysis.d2min.d2min_windows`).

        Parameters
        ----------
        window : float
            Strain window Δγ, a whole multiple of ``record_every`` (default 0.005).
        factor : float
            Neighbours within ``factor`` (R_i + R_j) at the window start (default 1.2).
        stride : int, optional
            Frames between window starts (default: the window).

        Returns
        -------
        DataArray
            ``d2min`` (window, particle) in ⟨R⟩², computed eagerly (frames read in a few
            computes). The whole trajectory is needed: a subset of particles is refused.
        """
        return _d2min.d2min_windows(self._ds, window, factor, stride)

    def analyze(self, options=None, progress=False, num_workers=None, **changes) -> xr.Dataset:
        """Every analysis of this trajectory as one results Dataset (`polyshear.analysis.run.analyze`).

        Parameters
        ----------
        options : AnalysisOptions, optional
            All parameters at once (default: the paper's).
        progress : bool
            A progress bar (a widget in notebooks).
        num_workers : int, optional
            Local threads (default: the active dask.distributed client, else dask's default).
        **changes
            The command line's names: ``window``, ``stride``, ``affine_y``, ``relative``,
            ``radius_bins``, ``reference_range``, ``r_max``, ``n_r``, ``n_theta``,
            ``xy_extent``, ``n_xy``, ``far_offset``, ``far_max``, ``d2min_factor``,
            ``blocks``, ``chunk`` (or the `AnalysisOptions` field names);
            `polyshear.analysis.keywords`.

        Returns
        -------
        Dataset
            ``data_schema/results.json``. Refused (`polyshear.InputError`) for a subset
            of the particles; r_max/far_max left at their defaults follow the box.
        """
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
