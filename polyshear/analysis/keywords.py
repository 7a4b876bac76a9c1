"""The keyword arguments of ``analyze(ds, ...)``: the command line's names and the fields of
`AnalysisOptions`/`FieldGrid`, turned into one options object; and the defaults that
follow the box.

Names (both spellings are accepted; the command line's come first):

=====================  ===============================  ==================
``analyze`` / CLI      option                           CLI flag
=====================  ===============================  ==================
``blocks``             ``n_blocks``                     ``--blocks``
``chunk``              ``chunk_windows``                ``--chunk``
``reference_range``    ``reference_ranges``             ``--reference-range``
``r_max``, ``n_r``,    ``grid.r_max``, ``grid.n_r``,    ``--r-max``, ...
``n_theta``,           ``grid.n_theta``,
``xy_extent``,         ``grid.xy_extent``,
``n_xy``               ``grid.n_xy``
=====================  ===============================  ==================

every other `AnalysisOptions` field (``window``, ``stride``, ``affine_y``, ``relative``,
``radius_bins``, ``far_offset``, ``far_max``, ``d2min_factor``, ``rstar_degree``) under
its own name, which is also its flag's.

Defaults that follow the box: the polar field's ``r_max`` and the far field's
``far_max`` default to min(40, L/2) and ``xy_extent`` to min(20, r_max), so a small box
(N < 2500 at the paper's φ) is analysed instead of refused; a value given explicitly is
used as given (and refused if it does not fit). The reduction is recorded in the
results' ``box_defaults_note`` attribute.
"""

from __future__ import annotations

import dataclasses

from polyshear.analysis.fields import FieldGrid
from polyshear.errors import InputError

ALIASES = {"blocks": "n_blocks", "chunk": "chunk_windows", "reference_range": "reference_ranges"}
GRID_FIELDS = ("r_max", "n_r", "n_theta", "xy_extent", "n_xy")


def resolve(options, box_length: float, changes: dict):
    """``(options, note)``: ``options`` with ``changes`` applied and the box-following defaults.

    Raises `InputError` naming an unknown keyword, or one given under both its names.
    """
    fields = {f.name for f in dataclasses.fields(options)}
    explicit = set()
    direct, grid = {}, {}
    for key, value in changes.items():
        name = ALIASES.get(key, key)
        if name in direct or name in grid:
            raise InputError(f"analysis option {name!r} given twice (as {key!r} and another name)")
        if name in GRID_FIELDS:
            grid[name] = value
        elif name in fields:
            direct[name] = value
        else:
            raise InputError(f"unknown analysis option {key!r} (known: {', '.join(sorted(fields | set(GRID_FIELDS) | set(ALIASES)))})")
        explicit.add(name)
    if "reference_ranges" in direct and direct["reference_ranges"] is not None:
        direct["reference_ranges"] = tuple(tuple(map(float, r)) for r in direct["reference_ranges"])
    if grid:
        direct["grid"] = dataclasses.replace(direct.get("grid", options.grid), **grid)
    options = dataclasses.replace(options, **direct)
    return follow_box(options, box_length, explicit)


def follow_box(options, box_length: float, explicit=frozenset()):
    """``(options, note)`` with r_max, far_max and xy_extent at their defaults reduced to fit the box."""
    default_grid, default = FieldGrid(), type(options)()
    half = float(box_length) / 2
    grid, notes = options.grid, []
    if "r_max" not in explicit and grid.r_max == default_grid.r_max and grid.r_max > half:
        grid = dataclasses.replace(grid, r_max=half)
        notes.append(f"r_max = min({default_grid.r_max:g}, L/2) = {half:g}")
    if "xy_extent" not in explicit and grid.xy_extent == default_grid.xy_extent and grid.xy_extent > grid.r_max:
        grid = dataclasses.replace(grid, xy_extent=grid.r_max)
        notes.append(f"xy_extent = min({default_grid.xy_extent:g}, r_max) = {grid.r_max:g}")
    far_max = options.far_max
    if "far_max" not in explicit and far_max == default.far_max and far_max > half:
        far_max = half
        notes.append(f"far_max = min({default.far_max:g}, L/2) = {half:g}")
    note = ""
    if notes:
        note = f"defaults reduced to fit the box (L = {float(box_length):g}): " + "; ".join(notes)
    return dataclasses.replace(options, grid=grid, far_max=far_max), note
