"""The ``ds.polyshear`` accessor: one-line forwards to the plain functions (no state).

    import polyshear
    ds = polyshear.open_trajectory("run.nc")
    na = ds.polyshear.nonaffine(window=0.01)
    res = ds.polyshear.analyze(reference_ranges=((2.0, 2.8),))
    ds.polyshear.to_gsd("run.gsd")
    res.polyshear.plot_msd()          # on a results Dataset: the paper's panels (polyshear.plots)

The trajectory methods need a trajectory, the ``plot_*`` methods a results Dataset (its
``schema`` attribute says which); the other kind is refused with `polyshear.InputError`.
"""

from __future__ import annotations

import xarray as xr

from polyshear.analysis import run as _run
from polyshear.analysis import d2min as _d2min
from polyshear.analysis import nonaffine as _nonaffine
from polyshear import export as _export
from polyshear import plots as _plots


@xr.register_dataset_accessor("polyshear")
class PolyshearAccessor:
    def __init__(self, ds: xr.Dataset):
        self._ds = ds

    def _trajectory(self, what: str) -> xr.Dataset:
        """The Dataset, refused in one line if it is a results Dataset (the plots' kind)."""
        if str(self._ds.attrs.get("schema", "")).startswith(_plots.RESULTS_TAG):
            from polyshear.errors import InputError

            raise InputError(f"{what} needs a trajectory, got a results Dataset (its plots: res.polyshear.plot_msd(), ...)")
        return self._ds

    def unwrapped(self) -> xr.DataArray:
        """`polyshear.analysis.nonaffine.unwrapped_positions`.

        Unwrapped (continuous) positions of a trajectory.

        Returns
        -------
        xarray.DataArray
            u (frame, particle, spatial) in ⟨R⟩, lazy for a dask-backed trajectory.
        """
        return _nonaffine.unwrapped_positions(self._trajectory("unwrapped"))

    def nonaffine(self, window=_nonaffine.DEFAULT_WINDOW, affine_y="start", stride=None) -> xr.DataArray:
        """`polyshear.analysis.nonaffine.nonaffine_displacement`.

        The nonaffine displacement of every window (paper eq. 1).

        Parameters
        ----------
        window : float
            Strain window Δγ, a whole multiple of ``record_every`` (default 0.005).
        affine_y : {"start", "mid"}
            The y of the affine term Δγ·y·x̂: window-start unwrapped (the paper's) or window-mid.
        stride : int, optional
            Frames between window starts (default: the window).

        Returns
        -------
        xarray.DataArray
            Δr_NA (window, particle, spatial) in ⟨R⟩, lazy for a dask-backed trajectory, with
            ``start_frame``, ``end_frame``, ``start_strain``, ``dstrain`` per window.
        """
        return _nonaffine.nonaffine_displacement(self._trajectory("nonaffine"), window, affine_y, stride)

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
        return _d2min.d2min_windows(self._trajectory("d2min"), window, factor, stride)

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
        return _run.analyze(self._trajectory("analyze"), options, progress=progress, num_workers=num_workers, **changes)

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
        return _export.to_gsd(self._trajectory("to_gsd"), path, overwrite=overwrite, source=source)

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
        return _export.to_amber(self._trajectory("to_amber"), path, overwrite=overwrite, unwrapped=unwrapped, source=source)

    def plot_msd(self, ax=None, var="msd", log=True, label=None, **kwargs):
        """⟨Δr²_NA⟩ versus the bins' mean radius with error bars (paper Fig. 2a; `polyshear.plots.plot_msd`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw (default: a new figure).
        var : str
            ``"msd"`` or ``"d2min"`` (any radius-bin variable with an ``_error``).
        log : bool
            Logarithmic axes, as in the paper.
        label : str, optional
            Legend entry (default: the number of runs and the kind of error bars).
        **kwargs
            Passed to `matplotlib.axes.Axes.errorbar`.

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``. Between-run error bars where the results hold finite
            ``{var}_error_between_runs`` (3 or more runs pooled), else within-run ones.
            A trajectory is refused (`polyshear.InputError`).
        """
        return _plots.plot_msd(self._ds, ax=ax, var=var, log=log, label=label, **kwargs)

    def plot_flow(self, reference=None, ax=None, kind="arrows", max_arrows=_plots.MAX_ARROWS, shown_r=None,
                  colorbar=True):
        """The mean nonaffine flow around one reference range (paper Figs. 2b, 3; `polyshear.plots.plot_flow`).

        Parameters
        ----------
        reference : str, float, (float, float) or None
            The range's label (``"2-2.8"``), lower edge, (lower, upper), or None for the first.
        ax : matplotlib.axes.Axes, optional
            Where to draw (default: a new figure).
        kind : {"arrows", "radial"}
            The vector field ⟨Δr_NA⟩(x, y) as arrows, or its radial component ⟨Δr_NA·r̂⟩(r, θ)
            as a colour map.
        max_arrows : int or None
            Arrows per side at most (bins merged 2×2, count-weighted); None keeps every bin.
        shown_r : float, optional
            Radial map: the largest distance drawn (default: all).
        colorbar : bool
            Add a colour bar.

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``, the mean reference disk drawn at the origin. A trajectory is refused.
        """
        return _plots.plot_flow(self._ds, reference=reference, ax=ax, kind=kind, max_arrows=max_arrows,
                                shown_r=shown_r, colorbar=colorbar)

    def plot_a2(self, ax=None, fit=True, label=None, **kwargs):
        """Far-field ⟨A₂⟩ versus R with the quadratic fit and R* (paper Fig. 4b; `polyshear.plots.plot_a2`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw (default: a new figure).
        fit : bool
            Draw the fit and mark R* where it exists.
        label : str, optional
            Legend entry (default: the number of runs and the kind of error bars).
        **kwargs
            Passed to `matplotlib.axes.Axes.errorbar`.

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``. Error bars between runs where the results hold them, else within runs.
            A trajectory is refused (`polyshear.InputError`).
        """
        return _plots.plot_a2(self._ds, ax=ax, fit=fit, label=label, **kwargs)
