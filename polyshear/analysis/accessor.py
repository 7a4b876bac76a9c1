"""The ``ds.polyshear`` accessor: one-line forwards to the plain functions (no state).

    import polyshear
    ds = polyshear.open_trajectory("run.nc")
    na = ds.polyshear.nonaffine(window=0.01)
    res = ds.polyshear.analyze(reference_ranges=((2.0, 2.8),))
"""

from __future__ import annotations

import xarray as xr

from polyshear.analysis import pipeline as _pipeline
from polyshear.analysis import d2min as _d2min
from polyshear.analysis import nonaffine as _nonaffine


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
        """`polyshear.analysis.pipeline.analyze`."""
        return _pipeline.analyze(self._ds, options, progress=progress, num_workers=num_workers, **changes)
