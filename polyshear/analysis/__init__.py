"""Analyses of trajectories: nonaffine motion by disk size, flow fields, A₂, R*, D²_min.

Public functions (plain arrays or xarray objects in, labelled xarray objects out):

- `nonaffine_displacement(ds, window=0.005, affine_y="start", stride=None)` → DataArray
  (window, particle, spatial); `unwrapped_positions(ds)`; `window_frames(...)`.
- `analyze(ds, options=None, progress=False, num_workers=None, **changes)` → results
  Dataset (``data_schema/results.json``): ⟨Δr²_NA⟩(R) and β, flow fields (Cartesian and
  polar), A₂(R_i, r), far-field ⟨A₂⟩(R), R*, fractions above R*, ⟨D²_min⟩(R), all with
  counts and block-jackknife errors. `AnalysisOptions` holds every parameter;
  `accumulate` / `results_dataset` are its two halves.
- `bin_pairs(pos, disp, L, shifts, classes, grid)` (the Numba pair binning),
  `reference_classes(radius, ranges, bin_edges)`, `FieldGrid`.
- `fit_a2(polar_sums)`, `far_field(...)`, `power_law(...)`, `zero_crossing(...)`,
  `fraction_above(...)`, `rstar_versus_delta(results)` across systems.
- `d2min_windows(ds, window, factor)` → DataArray (window, particle); `d2min_frame(...)`.

Importing this package registers the ``ds.polyshear`` accessor.
"""

from polyshear.analysis import accessor  # noqa: F401  (registers ds.polyshear)
from polyshear.analysis.pipeline import AnalysisOptions, accumulate, results_dataset
from polyshear.analysis.run import analyze
from polyshear.analysis.d2min import d2min_frame, d2min_windows
from polyshear.analysis.fields import FieldGrid, bin_pairs, reference_classes
from polyshear.analysis.fits import far_field, fit_a2, fraction_above, power_law, rstar_versus_delta, zero_crossing
from polyshear.analysis.nonaffine import nonaffine_displacement, unwrapped_positions, window_frames

__all__ = [
    "AnalysisOptions", "FieldGrid", "accumulate", "analyze", "bin_pairs", "d2min_frame", "d2min_windows",
    "far_field", "fit_a2", "fraction_above", "nonaffine_displacement", "power_law", "reference_classes",
    "results_dataset", "rstar_versus_delta", "unwrapped_positions", "window_frames", "zero_crossing",
]
